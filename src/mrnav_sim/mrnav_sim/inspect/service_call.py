"""``mrnav-topic service list | call``: the graph's services, and a call of a std_srvs one, without ros2cli.

Enough to drive a run from a plain checkout (no ros2 CLI wheelhouse): resume a ``--pause-at`` pause
(``service call /mrnav/sim/start``), pause it (``/mrnav/sim/pause``) or switch the pace
(``service call /mrnav/sim/set_realtime true``). Only ``std_srvs`` services are called: ``Trigger`` and
``Empty`` take no argument, ``SetBool`` takes ``true`` or ``false``. The response is printed as
``ros2 service call`` prints it; exit 0 when the call was answered (and, for Trigger and SetBool, its
``success`` is true), 1 otherwise (no such service within ``--timeout``, no answer, ``success: false``, a type
it cannot call).
"""
from __future__ import annotations

import sys
from typing import Any, Optional

CALLABLE = ("std_srvs/srv/Trigger", "std_srvs/srv/SetBool", "std_srvs/srv/Empty")
"""Service types ``service call`` can call (their requests are empty or one boolean)."""


class ServiceCallError(RuntimeError):
    """A service that cannot be called as asked; the message says why."""


def service_types(node, name: str) -> Optional[list[str]]:
    """The types of the service ``name`` on the graph, or None when it is not there."""
    for n, types in node.get_service_names_and_types():
        if n == name:
            return list(types)
    return None


def request_for(type_name: str, value: Optional[str]) -> Any:
    """The request of a ``CALLABLE`` type: ``value`` ('true' / 'false') is SetBool's ``data``, and no other's."""
    from std_srvs.srv import Empty, SetBool, Trigger

    if type_name == "std_srvs/srv/SetBool":
        if value is None or value.lower() not in ("true", "false"):
            raise ServiceCallError(f"a {type_name} takes true or false, got {value!r}")
        return SetBool, SetBool.Request(data=value.lower() == "true")
    if value is not None:
        raise ServiceCallError(f"a {type_name} takes no argument, got {value!r}")
    cls = Trigger if type_name == "std_srvs/srv/Trigger" else Empty
    return cls, cls.Request()


def cmd_service_list(session, args) -> int:
    """``service list``: after discovery has settled, as ``topic list`` and ``node list`` wait (a list after a fixed
    second lacked most services in 4 of 8 runs beside a held graph, and was empty in 2)."""
    from mrnav_sim.inspect.cli import _discover, domain_note

    print(domain_note(what="services"), file=sys.stderr)
    if not _discover(session, args.spin_time, services=True):
        return 0
    own = f"/{session.node.get_name()}/"  # this command's own node's services are not the graph's
    for name, types in sorted(session.node.get_service_names_and_types()):
        if name.startswith(own):
            continue
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_service_call(session, args) -> int:
    name = session.expand(args.service)
    session.spin_until(lambda: service_types(session.node, name) is not None, args.timeout)
    if session.stop.requested:
        raise KeyboardInterrupt
    types = service_types(session.node, name)
    if types is None:
        print(f"error: service '{name}' does not appear on the graph within {args.timeout:g} s; see `service list`",
              file=sys.stderr)
        return 1
    if types[0] not in CALLABLE:
        print(f"error: service '{name}' is a {types[0]}; this command calls {', '.join(CALLABLE)} only",
              file=sys.stderr)
        return 1
    try:
        cls, request = request_for(types[0], args.value)
    except ServiceCallError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    client = session.node.create_client(cls, name)
    if not session.spin_until(client.service_is_ready, args.timeout):
        print(f"error: service '{name}' has no server ready within {args.timeout:g} s", file=sys.stderr)
        return 1
    print(f"requester: making request: {request!r}", flush=True)
    future = client.call_async(request)
    if not session.spin_until(future.done, args.timeout):
        print(f"error: no response from '{name}' within {args.timeout:g} s", file=sys.stderr)
        return 1
    response = future.result()
    print(f"\nresponse:\n{response!r}\n", flush=True)
    return 0 if getattr(response, "success", True) else 1


def add_parser(groups, positive_float) -> None:
    """The ``service`` group of ``mrnav-topic`` (``groups``: its subparsers)."""
    service = groups.add_parser("service", help="service verbs: list, call (std_srvs only)")
    verbs = service.add_subparsers(dest="verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list the services on the graph")
    p.add_argument("-t", "--show-types", action="store_true", help="also print each service's type")
    p.add_argument("--spin-time", type=positive_float, default=1.0, metavar="S",
                   help="seconds of discovery at least (default: 1); then until the graph has been still for 2 s")
    p.set_defaults(run=cmd_service_list)
    p = verbs.add_parser("call", help="call a std_srvs service (Trigger, Empty; SetBool with true or false)")
    p.add_argument("service", metavar="SERVICE", help="service name, e.g. /mrnav/sim/start")
    p.add_argument("value", nargs="?", default=None, metavar="true|false", help="SetBool's data")
    p.add_argument("--timeout", type=positive_float, default=5.0, metavar="S",
                   help="seconds to wait for the service, its server and its answer (default: 5)")
    p.set_defaults(run=cmd_service_call)
