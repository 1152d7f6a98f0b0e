"""Inspect live topics without ros2cli: ``topic list | echo | hz | info``, printed like ``ros2 topic``
(services: :mod:`.service_call`).

``ros2 topic echo`` and friends are not installable from PyPI, so this command gives the
same views of a running mrnav graph with nothing but rclpy. On a machine with a full
ROS 2 Jazzy install, ``ros2 topic echo /robot1/odom`` shows the same thing: the mrnav
nodes are ordinary ROS 2 nodes.

Usage
-----
::

    python -m mrnav_sim.inspect.cli topic list [-t] [-c] [-a] [--spin-time S]
    python -m mrnav_sim.inspect.cli topic echo TOPIC [--once] [--count N] [--timeout S]
                                   [--message-timeout S] [--field PATH] [--full-length]
                                   [--truncate-length L] [--no-arr] [--no-str] [--flow-style]
    python -m mrnav_sim.inspect.cli topic hz TOPIC [--window N] [--count N] [--timeout S]
    python -m mrnav_sim.inspect.cli topic info TOPIC [-v] [--timeout S]

(``mrnav-topic ...`` is the same command as a console script.)

- ``list``: topic names seen on the graph after ``--spin-time`` seconds of discovery and then until
  the sets of topics and nodes have not changed for ``SETTLE_TIME`` (2 s), at most ``MAX_SETTLE`` (10 s) more (a list cut
  there says on stderr that it may be incomplete); stderr names the domain it looked at;
  ``-t`` adds the types (``/robot1/odom [nav_msgs/msg/Odometry]``), ``-c`` prints the count.
- ``echo``: every message as YAML, messages separated by ``---``; ``--once`` / ``--count N``
  stop after 1 / N messages. Strings and arrays longer than 128 are cut (``...``) unless
  ``--full-length``. ``--field pose.pose.position`` prints one field only.
- ``hz``: once per second, ``average rate: X`` and ``min: ... max: ... std dev: ... window: N``
  over the last ``--window`` receipt intervals (wall-clock receipt times, like
  ``ros2 topic hz --wall-time``); ``--count N`` stops after N reports.
- ``info``: type, publisher count, subscription count; ``-v`` adds every endpoint with its QoS.

Behaviour
---------
- The message type comes from the graph (``get_topic_names_and_types``) and its Python
  class is imported from ``pkg/msg/Name``; no type argument is needed.
- ``echo``/``hz``/``info`` wait up to ``--timeout`` seconds (default 5) for the topic to
  have a publisher; a topic that never appears gives a message on stderr and exit code 1.
- The subscription QoS adapts to the publishers, as ``ros2 topic echo`` does: transient
  local when every publisher is transient local (latched topics such as ``/<robot>/plan``
  deliver their last message), best effort when any publisher is best effort (``/clock``),
  reliable and volatile otherwise.
- The domain is the one in ``ROS_DOMAIN_ID`` (and ``ROS_AUTOMATIC_DISCOVERY_RANGE``).
- Ctrl-C (SIGINT) or SIGTERM ends it cleanly with exit code 0.

Exit codes: 0 success or interrupted; 1 unknown topic, unknown or ambiguous type, bad field,
no message within ``--message-timeout``; 2 bad command line (argparse) or a ``ROS_DOMAIN_ID`` that is no domain.
"""
from __future__ import annotations

import argparse
import difflib
import importlib
import math
import os
import signal
import sys
import time
from typing import Any, Callable, Optional, Sequence

from mrnav_sim.inspect.msg_format import get_field, value_to_yaml
from mrnav_sim.inspect.service_call import add_parser as add_service_parser
from mrnav_sim.inspect.topic_rate import DEFAULT_WINDOW, RateMeter, RateStats  # noqa: F401 (re-exported)

DEFAULT_TIMEOUT = 5.0
"""Default wait for a topic to appear on the graph [s]."""
DEFAULT_TRUNCATE_LENGTH = 128
"""Strings and arrays longer than this are cut in ``echo`` unless ``--full-length``."""
QUIET_NOTE_AFTER = 5.0
"""``topic hz`` says on stderr why it prints nothing when at most one message came in this long [s]."""
_POLL = 0.05  # graph polling / spin period [s]
SETTLE_TIME = 2.0
"""``topic list`` waits until the sets of topics and nodes have not changed for this long [s] (at 1 s, 3 lists of 9
on a busy machine lacked the topic that only a launcher's own participant has: it was discovered later)."""
MAX_SETTLE = 10.0
"""...but at most this long after ``--spin-time`` [s]."""
_UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw placeholder before node discovery


class InspectError(Exception):
    """A user-facing failure: printed as ``error: ...`` on stderr, exit code 1."""


# --------------------------------------------------------------------------- pure helpers


def import_message_class(type_name: str) -> type:
    """The Python class of a ROS message type name.

    Parameters
    ----------
    type_name : str
        ``'pkg/msg/Name'`` (as the graph reports it) or ``'pkg/Name'``.

    Returns
    -------
    type
        e.g. ``nav_msgs.msg.Odometry``.

    Raises
    ------
    InspectError
        When the name is malformed, the package is not installed or has no such message.
    """
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "action" and parts[0] and "_" in parts[2]:
        return _import_action_message(type_name, parts[0], parts[2])
    if len(parts) == 3 and parts[1] == "msg" and parts[0] and parts[2]:
        pkg, name = parts[0], parts[2]
    elif len(parts) == 2 and parts[0] and parts[1]:
        pkg, name = parts
    else:
        raise InspectError(f"invalid message type '{type_name}' (expected 'pkg/msg/Name')")
    try:
        module = importlib.import_module(f"{pkg}.msg")
    except ImportError as exc:
        raise InspectError(
            f"unknown message type '{type_name}': Python package '{pkg}' is not installed ({exc})"
        ) from None
    cls = getattr(module, name, None)
    if not isinstance(cls, type) or not hasattr(cls, "get_fields_and_field_types"):
        raise InspectError(f"unknown message type '{type_name}': '{pkg}.msg' has no message '{name}'")
    return cls


def _import_action_message(type_name: str, pkg: str, name: str) -> type:
    """The class of an action's implied message ``pkg/action/<Action>_<Part>`` (``FeedbackMessage`` on the
    ``_action/feedback`` topic; also ``Goal``, ``Result``, ``Feedback``), as ``ros2 topic`` finds it."""
    action, part = name.split("_", 1)
    try:
        module = importlib.import_module(f"{pkg}.action")
    except ImportError as exc:
        raise InspectError(f"unknown message type '{type_name}': Python package '{pkg}' is not installed "
                           f"({exc})") from None
    cls = getattr(module, action, None)
    cls = getattr(cls, part, None) or getattr(getattr(cls, "Impl", None), part, None)
    if not isinstance(cls, type) or not hasattr(cls, "get_fields_and_field_types"):
        raise InspectError(f"unknown message type '{type_name}': '{pkg}.action' has no action message '{name}'")
    return cls


OWN_TOPICS = frozenset({"/parameter_events", "/rosout"})
"""The topics this tool's own node publishes (every rclpy node does): not a sign of a graph."""


class Settle:
    """Tells when a growing set (topics discovered over time) has settled: unchanged for ``quiet`` seconds.

    Feed it ``update(items, now, ready)`` with the current set and a monotonic time [s]; ``settled`` is True
    once the set has not changed for ``quiet`` s while ``ready`` (for the topic list: another node has been
    seen; a set of the tool's own topics alone is not a graph discovered yet, however still it stays).
    """

    def __init__(self, quiet: float = SETTLE_TIME) -> None:
        self.quiet = quiet
        self.items: Optional[frozenset] = None
        self.since = 0.0

    def update(self, items, now: float, ready: bool = True) -> bool:
        items = frozenset(items)
        if items != self.items or not ready:
            self.items, self.since = (items if ready else None), now
        return self.settled_at(now)

    def settled_at(self, now: float) -> bool:
        return self.items is not None and now - self.since >= self.quiet


def domain_note(environ: Optional[dict] = None, what: str = "topics") -> str:
    """The line that says which ROS domain a listing (of ``what``) looked at (from ``ROS_DOMAIN_ID``)."""
    env = os.environ if environ is None else environ
    domain = env.get("ROS_DOMAIN_ID", "").strip()
    scope = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip() or "SUBNET (the default)"
    if not domain:
        return ("note: ROS_DOMAIN_ID is not set: this is domain 0, the default. An mrnav run is on the domain its "
                "launcher printed ('ROS_DOMAIN_ID=N'): export ROS_DOMAIN_ID=N ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
    return f"note: {what} of ROS_DOMAIN_ID={domain} (discovery range {scope})"


def choose_qos_settings(publishers: Sequence[tuple[bool, bool]]) -> tuple[bool, bool]:
    """Subscription QoS that receives from every publisher, as ``ros2 topic echo`` picks it.

    Parameters
    ----------
    publishers : sequence of (reliable, transient_local) per publisher

    Returns
    -------
    (reliable, transient_local) : tuple of bool
        Reliable only if every publisher is reliable (a reliable subscription does not
        match a best-effort publisher); transient local only if every publisher is
        (a transient-local subscription does not match a volatile publisher). With no
        publisher known: reliable, volatile.
    """
    if not publishers:
        return True, False
    return all(r for r, _ in publishers), all(d for _, d in publishers)


# --------------------------------------------------------------------------- ROS side


class _Stop:
    """Set by SIGINT/SIGTERM; every wait loop checks it."""

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, signum: int, frame: Any) -> None:  # signal handler
        self.requested = True


class _Session:
    """One hidden rclpy node on a private context, with a polling spin loop."""

    def __init__(self, stop: _Stop) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.stop = stop
        self.context = Context()
        # Domain from ROS_DOMAIN_ID (rclpy reads it); our own handlers, not rclpy's.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(
            f"_mrnav_topic_{os.getpid()}",
            context=self.context,
            enable_rosout=False,
            start_parameter_services=False,
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=0.5)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                self.context.shutdown()

    # -- waiting ------------------------------------------------------------------

    def spin_until(self, done: Callable[[], bool], timeout: Optional[float]) -> bool:
        """Spin until ``done()`` (True), the deadline or a stop request (False)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self.stop.requested:
            if done():
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
            left = _POLL if deadline is None else max(0.0, min(_POLL, deadline - time.monotonic()))
            self.executor.spin_once(timeout_sec=left)
        return False

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    # -- graph ----------------------------------------------------------------------

    def expand(self, topic: str) -> str:
        """Fully qualified topic name (relative names resolve in the root namespace)."""
        from rclpy.expand_topic_name import expand_topic_name
        from rclpy.validate_full_topic_name import validate_full_topic_name

        try:
            name = expand_topic_name(topic, self.node.get_name(), self.node.get_namespace())
            validate_full_topic_name(name)
        except Exception as exc:  # rclpy raises several exception types here
            raise InspectError(f"invalid topic name '{topic}': {exc}") from None
        return name

    def topic_types(self, name: str) -> Optional[list[str]]:
        for n, types in self.node.get_topic_names_and_types():
            if n == name:
                return list(types)
        return None

    def wait_for_topic(self, topic: str, timeout: float, receives: bool = True) -> tuple[str, type]:
        """Wait until ``topic`` has a publisher; return its full name and message class.

        A topic that is on the graph with subscribers only is accepted at the deadline
        (with a warning): publishers may still come (``receives``: the command then waits for their messages).
        """
        name = self.expand(topic)
        found = self.spin_until(lambda: self.node.count_publishers(name) > 0, timeout)
        if self.stop.requested:
            raise KeyboardInterrupt
        types = self.topic_types(name)
        if types is None:
            others = [n for n in self.node.get_node_names() if n != self.node.get_name()]
            near = difflib.get_close_matches(name, [t for t, _ in self.node.get_topic_names_and_types()], n=1)
            raise InspectError(
                f"topic '{name}' does not appear on the graph within {timeout:g} s "
                f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}); "
                + (f"did you mean '{near[0]}'? " if near else "")
                + ("see `topic list` for the topics there are" if others else
                   f"no other ROS node was seen there in {timeout:g} s: is the run on this domain (and discovery "
                   "range)?")
            )
        if len(types) > 1:
            raise InspectError(f"topic '{name}' has more than one type: {', '.join(types)}")
        if not found:
            print(f"warning: topic '{name}' has no publisher yet" + ("; waiting for messages" if receives else ""),
                  file=sys.stderr)
        return name, import_message_class(types[0])

    def adapted_qos(self, name: str, depth: int = 10):
        """QoS profile matching the current publishers of ``name`` (see choose_qos_settings)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        pubs = [
            (
                info.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
            )
            for info in self.node.get_publishers_info_by_topic(name)
        ]
        reliable, transient_local = choose_qos_settings(pubs)
        if pubs and not reliable and any(r for r, _ in pubs):
            print(
                "warning: some, but not all, publishers offer RELIABLE; subscribing BEST_EFFORT",
                file=sys.stderr,
            )
        if pubs and not transient_local and any(d for _, d in pubs):
            print(
                "warning: some, but not all, publishers offer TRANSIENT_LOCAL; subscribing VOLATILE",
                file=sys.stderr,
            )
        return QoSProfile(
            depth=depth,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
        )


# --------------------------------------------------------------------------- verbs


def _out(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


def _discover(session: _Session, spin_time: float, services: bool = False) -> bool:
    """Spin ``spin_time`` [s], then until the graph's topics and nodes (and its services, with ``services``) have
    been still for SETTLE_TIME (at most MAX_SETTLE more), warning on stderr when no other node showed or the graph
    was still changing; False when stopped (Ctrl-C)."""
    session.spin_for(spin_time)
    # Discovery of a large graph trickles in: go on until the topics and nodes have been still for SETTLE_TIME.
    settle = Settle()
    end = time.monotonic() + MAX_SETTLE
    names = lambda: {n for n, _ in session.node.get_topic_names_and_types()}  # noqa: E731
    # a participant's nodes can be seen before its topics: a new node starts the quiet time again as a new topic does
    graph = lambda: names() | {("node",) + tuple(n) for n in session.node.get_node_names_and_namespaces()} | (  # noqa: E731
        {("service", n) for n, _ in session.node.get_service_names_and_types()} if services else set())
    seen = [False]

    def others() -> bool:  # another node, or a topic no node of this tool publishes
        me = (session.node.get_name(), session.node.get_namespace())
        seen[0] = seen[0] or bool(names() - OWN_TOPICS) or any(
            tuple(n) != me for n in session.node.get_node_names_and_namespaces())
        return seen[0]

    settled = session.spin_until(
        lambda: settle.update(graph(), time.monotonic(), others()) or time.monotonic() > end, None)
    if session.stop.requested:
        return False
    if not seen[0]:
        print(f"warning: no other ROS node found after {spin_time + MAX_SETTLE:g} s of discovery: is the run on "
              "this domain (and discovery range)?", file=sys.stderr)
    elif settled and not settle.settled_at(time.monotonic()):
        print(f"warning: the {'topics, nodes and services' if services else 'topics and nodes'} were still changing after {spin_time + MAX_SETTLE:g} s of discovery; "
              "the list may be incomplete", file=sys.stderr)
    return True


def _cmd_list(session: _Session, args: argparse.Namespace) -> int:
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    print(domain_note(), file=sys.stderr)
    if not _discover(session, args.spin_time):
        return 0
    topics = sorted(session.node.get_topic_names_and_types())
    if not args.include_hidden_topics:
        topics = [(n, t) for n, t in topics if not topic_or_service_is_hidden(n)]
    if args.count_topics:
        _out(f"{len(topics)}\n")
        return 0
    for name, types in topics:
        _out(f"{name} [{', '.join(types)}]\n" if args.show_types else f"{name}\n")
    return 0


def _cmd_node_list(session: _Session, args: argparse.Namespace) -> int:
    """``node list``: the graph's nodes, fully qualified and sorted, as ``ros2 node list`` prints them."""
    print(domain_note(what="nodes"), file=sys.stderr)
    if not _discover(session, args.spin_time):
        return 0
    me = (session.node.get_name(), session.node.get_namespace())
    nodes = sorted({(ns.rstrip("/") + "/" + name) for name, ns in session.node.get_node_names_and_namespaces()
                    if (name, ns) != me})
    if args.count_nodes:
        _out(f"{len(nodes)}\n")
        return 0
    for name in nodes:
        _out(f"{name}\n")
    return 0


def _cmd_echo(session: _Session, args: argparse.Namespace) -> int:
    name, cls = session.wait_for_topic(args.topic, args.timeout)
    truncate = None if args.full_length else args.truncate_length
    wanted = 1 if args.once else args.count
    if args.field:
        get_field(cls(), args.field)  # fail early on a bad field path
    received = [0]

    def on_message(msg: Any) -> None:
        if wanted is not None and received[0] >= wanted:
            return
        received[0] += 1
        value = get_field(msg, args.field) if args.field else msg
        text = value_to_yaml(
            value, truncate_length=truncate, no_arr=args.no_arr, no_str=args.no_str, flow_style=args.flow_style
        )
        _out(text + "---\n")

    session.node.create_subscription(cls, name, on_message, session.adapted_qos(name))
    done = session.spin_until(
        lambda: wanted is not None and received[0] >= wanted, args.message_timeout
    )
    if not done and not session.stop.requested and args.message_timeout is not None and received[0] == 0:
        raise InspectError(f"no message on '{name}' within {args.message_timeout:g} s")
    return 0


def _cmd_hz(session: _Session, args: argparse.Namespace) -> int:
    name, cls = session.wait_for_topic(args.topic, args.timeout)
    meter = RateMeter(window=args.window)
    reports = [0]

    def on_message(_msg: Any) -> None:
        meter.add(time.monotonic())

    session.node.create_subscription(cls, name, on_message, session.adapted_qos(name))
    started, noted = time.monotonic(), [False]

    def report_and_check() -> bool:
        stats = meter.report()
        if stats is not None:
            _out(stats.format() + "\n")
            reports[0] += 1
        elif not noted[0] and meter.messages <= 1 and time.monotonic() - started >= QUIET_NOTE_AFTER:
            # ros2 topic hz prints nothing at all here; say why there is no rate yet
            noted[0] = True
            got = "one message" if meter.messages else "no message"
            print(f"note: {got} on '{name}' in {QUIET_NOTE_AFTER:g} s, so no rate yet (a latched topic such as a "
                  f"plan is published once, and again only when it changes); still listening", file=sys.stderr)
        return args.count is not None and reports[0] >= args.count

    session.spin_until(report_and_check, None)
    return 0


def _cmd_info(session: _Session, args: argparse.Namespace) -> int:
    name, _cls = session.wait_for_topic(args.topic, args.timeout, receives=False)
    types = session.topic_types(name) or []
    if args.verbose:
        # Endpoints are discovered before the names of their nodes (ros_discovery_info);
        # give the names a moment to arrive, as they do for the ros2cli daemon.
        def named() -> bool:
            infos = session.node.get_publishers_info_by_topic(name)
            infos += session.node.get_subscriptions_info_by_topic(name)
            return all(i.node_name != _UNKNOWN_NODE for i in infos)

        session.spin_until(named, min(args.timeout, 2.0))
    pubs = session.node.get_publishers_info_by_topic(name)
    subs = session.node.get_subscriptions_info_by_topic(name)
    lines = [f"Type: {', '.join(types)}"]
    if args.verbose:
        lines += ["", f"Publisher count: {len(pubs)}", ""]
        lines += [f"{info}\n" for info in pubs]
        lines += [f"Subscription count: {len(subs)}", ""]
        lines += [f"{info}\n" for info in subs]
    else:
        lines += [f"Publisher count: {len(pubs)}", f"Subscription count: {len(subs)}"]
    _out("\n".join(lines).rstrip("\n") + "\n")
    return 0


# --------------------------------------------------------------------------- command line


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got '{text}'")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0.0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a non-negative number of seconds, got '{text}'")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The ``mrnav-topic`` command line (see the module docstring)."""
    parser = argparse.ArgumentParser(
        prog="mrnav-topic",
        description="Inspect ROS 2 topics like `ros2 topic`, and list or call std_srvs services like "
                    "`ros2 service`, with rclpy only (no ros2cli).",
    )
    groups = parser.add_subparsers(dest="group", metavar="{topic,node,service}", required=True)
    topic = groups.add_parser("topic", help="topic verbs: list, echo, hz, info")
    verbs = topic.add_subparsers(dest="verb", metavar="VERB", required=True)

    p = verbs.add_parser("list", help="list the topics on the graph")
    p.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    p.add_argument("-c", "--count-topics", action="store_true", help="print the number of topics only")
    p.add_argument("-a", "--include-hidden-topics", action="store_true", help="also list hidden topics")
    p.add_argument("--spin-time", type=_non_negative_float, default=1.0, metavar="S",
                   help="seconds of discovery before listing (default: 1)")
    p.set_defaults(run=_cmd_list)

    def add_wait(q: argparse.ArgumentParser) -> None:
        q.add_argument("topic", metavar="TOPIC", help="topic name, e.g. /robot1/odom")
        q.add_argument("--timeout", type=_non_negative_float, default=DEFAULT_TIMEOUT, metavar="S",
                       help=f"seconds to wait for the topic to appear (default: {DEFAULT_TIMEOUT:g})")

    p = verbs.add_parser("echo", help="print the messages of a topic as YAML")
    add_wait(p)
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument("--count", type=_positive_int, default=None, metavar="N",
                   help="print N messages and exit")
    p.add_argument("--message-timeout", type=_non_negative_float, default=None, metavar="S",
                   help="stop after S seconds; exit 1 if no message arrived by then (default: no limit)")
    p.add_argument("--field", default=None, metavar="PATH",
                   help="print one field only, e.g. pose.pose.position")
    p.add_argument("--truncate-length", "-l", type=_positive_int, default=DEFAULT_TRUNCATE_LENGTH,
                   metavar="L", help=f"cut strings and arrays to L items (default: {DEFAULT_TRUNCATE_LENGTH})")
    p.add_argument("--full-length", "-f", action="store_true", help="never cut strings and arrays")
    p.add_argument("--no-arr", action="store_true", help="summarise array fields")
    p.add_argument("--no-str", action="store_true", help="summarise string fields")
    p.add_argument("--flow-style", action="store_true", help="one-line YAML flow style")
    p.set_defaults(run=_cmd_echo)

    p = verbs.add_parser("hz", help="print the average receiving rate of a topic")
    add_wait(p)
    p.add_argument("--window", "-w", type=_positive_int, default=DEFAULT_WINDOW, metavar="N",
                   help=f"number of intervals averaged (default: {DEFAULT_WINDOW})")
    p.add_argument("--count", type=_positive_int, default=None, metavar="N",
                   help="exit after N reports (default: run until Ctrl-C)")
    p.set_defaults(run=_cmd_hz)

    p = verbs.add_parser("info", help="print a topic's type and endpoint counts")
    add_wait(p)
    p.add_argument("-v", "--verbose", action="store_true", help="list every endpoint with its QoS")
    p.set_defaults(run=_cmd_info)
    node = groups.add_parser("node", help="node verbs: list")
    node_verbs = node.add_subparsers(dest="verb", metavar="VERB", required=True)
    p = node_verbs.add_parser("list", help="list the nodes on the graph")
    p.add_argument("-c", "--count-nodes", action="store_true", help="print the number of nodes only")
    p.add_argument("--spin-time", type=_non_negative_float, default=1.0, metavar="S",
                   help="seconds of discovery before the graph is watched until still (default: 1)")
    p.set_defaults(run=_cmd_node_list)
    add_service_parser(groups, _non_negative_float)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``mrnav-topic`` / ``python -m mrnav_sim.inspect.cli``; returns the exit code."""
    args = build_parser().parse_args(argv)
    domain = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if domain and not (domain.isdigit() and int(domain) <= 232):  # rclpy would raise, or Fast DDS print port errors
        print(f"error: ROS_DOMAIN_ID={domain}: must be an integer in 0..232 (the domain an mrnav launcher printed)",
              file=sys.stderr)
        return 2
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    session: Optional[_Session] = None
    try:
        session = _Session(stop)
        return args.run(session, args)
    except InspectError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:  # bad --field path (msg_format.get_field)
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:
        # Reader went away (`| head`): stop quietly, and keep the interpreter from
        # complaining again when it flushes stdout at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    finally:
        if session is not None:
            session.close()
        for s, handler in previous.items():
            signal.signal(s, handler)


if __name__ == "__main__":
    sys.exit(main())
