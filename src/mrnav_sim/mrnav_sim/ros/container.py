"""``python -m mrnav_sim.ros.container --spec FILE``: several mrnav nodes in one process, on one executor.

rclpy has no component container of its own, so this is mrnav's: it builds
every node listed in the spec file (JSON, written by the launcher, see
:func:`write_spec`) in one rclpy context (one DDS participant for all of them
in Jazzy) and spins them on one executor. Each node keeps its own name,
namespace, parameters and remappings (its ``--ros-args`` become the node's
``cli_args``), so the graph's topics are the same as with one process per node.

In-process hand-off: the volatile topics published and subscribed among the
container's nodes (simulator odometry to the controllers, their commands back)
are handed over as Python objects, without DDS, and published through DDS only
for subscribers outside the container (:mod:`mrnav_sim.ros.local_delivery`;
``MRNAV_LOCAL_DELIVERY=0`` turns it off). Step bridge: with ``MRNAV_STEP_BRIDGE=1``
(the launcher sets it for a split graph, ``--only``, unless it is set already) the
per-robot odometry and wheel commands that cross to another process go as one batch
per step and direction (:mod:`mrnav_sim.ros.step_bridge`); otherwise (unless
``MRNAV_STEP_BRIDGE=0``) the same module batches the per-robot step topics only for bag
recorders that subscribe the batches, so those need not subscribe each robot's topics.

Fault isolation: every callback of every node is guarded. An exception in one
node's callback is logged with its traceback, that node is removed from the
executor and destroyed, and the others go on. For a controller node the
container then publishes a latched ``FAULT`` ``controller_status`` for its
robot (the launcher reports it; the simulator's watchdog stops the robot). A
failing *critical* node (planner, simulator) ends the container with exit code 1.

Profiling: with ``MRNAV_CONTAINER_PROFILE=FILE`` in the environment the
container runs under :mod:`cProfile` and writes the statistics to ``FILE``
(read them with ``python -m pstats FILE``) when it ends.

Exit codes: 0 after SIGINT/SIGTERM; 1 when a critical node failed; 2 when a
node cannot be built from its configuration (or the spec file is unusable); a
critical node's own ``exit_code`` when it asks to stop (planner: no path).
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

# What the container knows how to build: kind -> (factory "module:Class", exceptions that mean "bad configuration",
# method called on the way out). Strings keep mrnav_sim free of imports of the other packages.
NODE_KINDS: dict[str, tuple[str, tuple[str, ...], Optional[str]]] = {
    "planner": ("mrnav_planner.planner_node:PlannerNode", ("mrnav_sim.model.scenario:ScenarioError",), None),
    "sim": ("mrnav_sim.sim.sim_node:SimNode", ("mrnav_sim.model.scenario:ScenarioError",), "_publish_status"),
    "controller": ("mrnav_controller.controller_node:ControllerNode", (), None),
}
# The module of each kind when run as its own process (mode "none").
NODE_MODULES = {kind: factory.split(":")[0] for kind, (factory, _, _) in NODE_KINDS.items()}


@dataclass
class Member:
    """One node of the container, as listed in the spec file."""

    name: str                       # the launcher's name for it (log lines, manifest)
    kind: str                       # a key of NODE_KINDS
    ros_args: Sequence[str] = ()    # what would follow ``--ros-args`` if it ran alone
    robot: Optional[str] = None     # the robot a controller serves
    critical: bool = True
    node: Any = None
    failed: Optional[str] = None    # why it was stopped
    _fail: Callable[[str], None] = field(default=lambda why: None, repr=False)


def write_spec(path: Path, members: Sequence[Member]) -> None:
    """Write the container's spec file: ``{"nodes": [{name, kind, ros_args, robot, critical}, ...]}``."""
    doc = {"nodes": [{"name": m.name, "kind": m.kind, "ros_args": list(m.ros_args), "robot": m.robot,
                      "critical": m.critical} for m in members]}
    Path(path).write_text(json.dumps(doc, indent=2) + "\n")


def read_spec(path: Path) -> list[Member]:
    """Read a spec file; raises ValueError with a readable reason when it cannot be used."""
    try:
        doc = json.loads(Path(path).read_text())
        members = [Member(name=str(d["name"]), kind=str(d["kind"]), ros_args=[str(a) for a in d.get("ros_args", [])],
                          robot=d.get("robot"), critical=bool(d.get("critical", True))) for d in doc["nodes"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"spec file {path}: {exc}") from None
    for m in members:
        if m.kind not in NODE_KINDS:
            raise ValueError(f"spec file {path}: node {m.name!r} has unknown kind {m.kind!r} "
                             f"(known: {', '.join(NODE_KINDS)})")
    if not members:
        raise ValueError(f"spec file {path}: no nodes")
    return members


def _load(ref: str):
    module, attr = ref.split(":")
    return getattr(importlib.import_module(module), attr)


class CallTally:
    """How many callbacks of the container's nodes the executor has run (the container's loop compares counts)."""

    __slots__ = ("n",)

    def __init__(self) -> None:
        self.n = 0


def _guard(member: Member, callback: Callable, tally: Optional[CallTally] = None) -> Callable:
    """``callback`` that, instead of raising, stops ``member`` (and does nothing once it is stopped);
    each call is counted in ``tally``."""
    tally = tally or CallTally()

    def guarded(*args, **kwargs):
        tally.n += 1
        if member.failed is not None:
            return None
        try:
            return callback(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - the point: one node's bug must not end the others
            print(f"container: exception in a callback of {member.name}; stopping that node only:\n"
                  f"{traceback.format_exc()}", file=sys.stderr, flush=True)
            member._fail(f"{type(exc).__name__}: {exc}")
            return None
    return guarded


def guard_callbacks(member: Member, tally: Optional[CallTally] = None) -> None:
    """Wrap the callbacks of every subscription, timer and service of ``member.node`` (see :func:`_guard`)."""
    node = member.node
    for entity in (*node.subscriptions, *node.timers, *node.services):
        entity.callback = _guard(member, entity.callback, tally)


def _counted(callback: Callable, tally: CallTally) -> Callable:
    def counted(*args, **kwargs):
        tally.n += 1
        return callback(*args, **kwargs)
    return counted


class Container:
    """The nodes of one spec file in one context and one executor (see the module docstring)."""

    def __init__(self, members: Sequence[Member], context) -> None:
        from rclpy.node import Node
        from rclpy.parameter import Parameter

        from mrnav_sim.ros.local_delivery import LocalDelivery
        from mrnav_sim.ros.node_main import make_executor

        self.members = list(members)
        self._critical = [m for m in self.members if m.critical]  # checked after every callback: keep it short
        self.context = context
        self.executor = make_executor(context)
        self.exit_code: Optional[int] = None
        self.to_remove: list[Member] = []
        self.tally = CallTally()  # callbacks run, to stop giving the executor rounds once one ran nothing
        self._next_full = 0.0  # monotonic time [s] from which a batch gets all READY_BUDGET rounds
        self._fault_pubs: list = []
        # In-process hand-off of the per-step topics (MRNAV_LOCAL_DELIVERY=0: every message through DDS).
        self.local = LocalDelivery() if os.environ.get("MRNAV_LOCAL_DELIVERY", "1") != "0" else None
        # Per-step messages to and from another process batched (MRNAV_STEP_BRIDGE=1, the launcher's default for
        # a split graph; see mrnav_sim.ros.step_bridge).
        self.bridge = None
        # The container's own node follows /clock for every member on simulated time (see share_clock).
        self.node = Node("mrnav_container", context=context, start_parameter_services=False,
                         parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)])

    def build(self) -> Optional[int]:
        """Build every node; returns 2 when one cannot be built from its configuration, else None."""
        bridge_mode = os.environ.get("MRNAV_STEP_BRIDGE")
        early = None
        if bridge_mode != "0":  # the batch publishers first: bag recorders then take the per-robot topics from them
            from mrnav_sim.ros.step_bridge import StepBridge

            early = StepBridge.batch_publishers(self.node)
        for m in self.members:
            factory, fatal_refs, _ = NODE_KINDS[m.kind]
            fatal = (ValueError, *(_load(r) for r in fatal_refs))
            try:
                m.node = _load(factory)(context=self.context, cli_args=["--ros-args", *m.ros_args],
                                        use_global_arguments=False)
            except fatal as exc:
                print(f"container: {m.name}: {exc}", file=sys.stderr, flush=True)
                return 2
            m._fail = lambda why, m=m: self._on_failure(m, why)
            self.share_clock(m.node)
            guard_callbacks(m, self.tally)
        wired = self.local.wire((m, m.node) for m in self.members) if self.local is not None else []
        if early is not None:  # "1": a split graph's bridge; unset: batches for bag recorders only
            self.bridge = StepBridge.build(self.node, ((m, m.node) for m in self.members), wired,
                                           peers=bridge_mode == "1", publishers=early)
        for m in self.members:
            self.executor.add_node(m.node)
        for sub in self.node.subscriptions:  # the shared /clock
            sub.callback = _counted(sub.callback, self.tally)
        self.executor.add_node(self.node)
        names = ", ".join(m.name for m in self.members)
        lanes = self.bridge.lanes.values() if self.bridge else ()
        bridged = [f"{lane.leaf} of {len(lane.taps) or len(lane.feeds)} robot(s) {'out' if lane.taps else 'in'}"
                   for lane in lanes if lane.taps or lane.feeds]
        recorded = [lane.leaf for lane in lanes if lane.records or lane.taps]
        self.node.get_logger().info(f"{len(self.members)} node(s) in one process on one executor: {names}"
                                    + (f"; {len(wired)} topic(s) handed over in the process" if wired else "")
                                    + (f"; step bridge for {', '.join(bridged)}" if bridged else "")
                                    + (f"; batches offered to bag recorders (sent while one subscribes) of "
                                       f"{', '.join(recorded)}" if recorded else ""))
        return None

    def spin_once(self, timeout_sec: float) -> None:
        """Run the executor (without waiting while handed-over messages are queued), then those messages.

        While handed-over messages keep coming (a lockstep chain never leaves the process), the executor
        gets ``READY_BUDGET`` rounds first: with one round per batch, services, actions and DDS subscriptions
        starved (a goal's pause request waited 3 to 15 s behind a running 10-robot fleet; 32 to 74 ms now).
        A round costs about 0.1 ms when nothing is ready (rclpy's EventsExecutor; 0.02 ms when it runs a
        callback), and 8 idle rounds per batch made the paper mission's step 3 ms instead of 0.9 ms: the rounds
        stop at the first one that ran no callback of the container's nodes (see :meth:`_run_ready`), except
        once every ``READY_PERIOD`` of wall time, when all ``READY_BUDGET`` rounds run: work the count does not
        see (an action's request, a client's response, a task resumed, the executor's own hand-offs) would
        otherwise get one round per batch and starve again (a live goal waited 3.7 s behind 10 robots, and one
        behind 25 robots was not served within 60 s).
        """
        local = self.local
        if local is not None and local.pending:
            now = time.monotonic()
            full = now >= self._next_full
            if full:
                self._next_full = now + self.READY_PERIOD
            self._run_ready(self.READY_BUDGET, stop_when_idle=not full)
            local.deliver()
        else:
            self.executor.spin_once(timeout_sec=timeout_sec)
            if local is not None:
                local.deliver()
        if self.bridge is not None:
            self.bridge.flush()

    READY_BUDGET = 8  # executor rounds per batch of handed-over messages (services, actions, DDS subscriptions)
    READY_PERIOD = 0.005  # [s] of wall time between batches that get all READY_BUDGET rounds, idle or not

    def _run_ready(self, budget: int, stop_when_idle: bool = True) -> None:
        """Give the executor up to ``budget`` rounds without waiting (each runs one ready callback, if any).

        With ``stop_when_idle`` they stop after the first round that ran none of the counted callbacks
        (subscriptions, timers and services of the members, the shared /clock): most likely nothing was ready.
        """
        tally = self.tally
        for _ in range(budget):
            before = tally.n
            self.executor.spin_once(timeout_sec=0.0)
            if stop_when_idle and tally.n == before:
                return

    def share_clock(self, node) -> None:
        """Drive ``node``'s simulated-time clock from the container's one ``/clock`` subscription.

        Each node on ``use_sim_time`` otherwise subscribes ``/clock`` itself: with N controllers the
        simulator's clock message is delivered N times per step. rclpy has no public API for a shared
        time source, so this moves the node's clock from its own TimeSource to the container's.
        """
        own = getattr(node, "_time_source", None)
        shared = getattr(self.node, "_time_source", None)
        if own is None or shared is None or not own.ros_time_is_active:
            return
        clock = node.get_clock()
        own.detach_node()  # destroys the node's /clock subscription
        own._associated_clocks.discard(clock)
        shared.attach_clock(clock)

    def _on_failure(self, m: Member, why: str) -> None:
        m.failed = why
        self.to_remove.append(m)
        if m.critical:
            self.exit_code = 1
        if m.kind == "controller" and m.robot:
            self._publish_fault(m.robot, f"controller crashed: {why}")

    def _publish_fault(self, robot: str, message: str) -> None:
        from mrnav_msgs.msg import ControllerStatus

        from mrnav_sim.ros import topics

        pub = self.node.create_publisher(ControllerStatus, f"/{robot}/{topics.CONTROLLER_STATUS}", topics.LATCHED)
        msg = ControllerStatus()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = topics.MAP_FRAME
        msg.state = ControllerStatus.FAULT
        msg.progress = 0.0
        msg.distance_to_goal = float("nan")
        msg.message = message
        pub.publish(msg)
        self._fault_pubs.append(pub)  # kept alive: the status is latched
        self.node.get_logger().error(f"{robot}: {message}; the other nodes go on")

    def remove_failed(self) -> None:
        """Take the failed nodes out of the executor and destroy them (outside any callback)."""
        while self.to_remove:
            self._detach(self.to_remove.pop())

    def _detach(self, m) -> None:
        """Take member ``m``'s node off the executor, the in-process hand-off and the step bridge, and destroy it."""
        self.executor.remove_node(m.node)
        if self.local is not None:
            self.local.drop(m)
        if self.bridge is not None:
            self.bridge.drop(m)
        m.node.destroy_node()

    def stop_requested(self) -> bool:
        """True when a critical node asks to end (planner without a path) or has failed."""
        for m in self._critical:
            if m.failed is None and getattr(m.node, "stop_requested", False):
                self.exit_code = getattr(m.node, "exit_code", 1) or 1
        return self.exit_code is not None

    def shutdown(self) -> None:
        for m in self.members:
            if m.node is None or m.failed is not None:
                continue
            on_exit = NODE_KINDS[m.kind][2]
            if on_exit:
                try:
                    getattr(m.node, on_exit)()
                    if self.bridge is not None:
                        self.bridge.flush()  # what it published on the way out
                except Exception:  # noqa: BLE001 - best effort on the way out
                    pass
            self._detach(m)
        self.remove_failed()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def main(argv: Optional[list[str]] = None) -> int:
    """Console entry point: build the nodes, spin until SIGINT/SIGTERM or a critical failure."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    from mrnav_sim.ros.node_main import StopFlag

    argv = sys.argv if argv is None else argv
    p = argparse.ArgumentParser(prog="python -m mrnav_sim.ros.container", description=__doc__.split("\n\n")[0])
    p.add_argument("--spec", type=Path, required=True, help="JSON spec file listing the nodes (see write_spec)")
    args = p.parse_args(remove_ros_args(argv)[1:])
    try:
        members = read_spec(args.spec)
    except ValueError as exc:
        print(f"container: {exc}", file=sys.stderr)
        return 2
    flag = StopFlag()
    previous = {s: signal.signal(s, flag) for s in (signal.SIGINT, signal.SIGTERM)}
    context = rclpy.Context()
    rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    container = Container(members, context)
    code = 0
    profile_file = os.environ.get("MRNAV_CONTAINER_PROFILE")
    profiler = None
    if profile_file:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    try:
        built = container.build()
        if built is not None:
            return built
        while not flag.stop and context.ok():
            container.spin_once(timeout_sec=0.05)
            container.remove_failed()
            if container.stop_requested():
                code = container.exit_code or 1
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(profile_file)
        t_stop = time.monotonic()
        container.shutdown()
        print(f"container: {len(members)} node(s) stopped in {time.monotonic() - t_stop:.1f} s", file=sys.stderr,
              flush=True)
        if container.bridge is not None:
            print(f"container: {container.bridge.summary()}", file=sys.stderr, flush=True)
        if context.ok():
            rclpy.shutdown(context=context)
        for s, handler in previous.items():
            signal.signal(s, handler)
    return code


if __name__ == "__main__":
    sys.exit(main())
