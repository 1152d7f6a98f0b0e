"""``python -m mrnav_planner.goal --robot NAME X Y [--yaw RAD] [--domain-id N] [--no-wait] [--timeout S]``
(``mrnav-goal``).

Sends one goal to ``/<robot>/navigate_to_pose`` (mrnav_msgs/action/NavigateToPose) of a running
mrnav graph, prints a feedback line about once per simulated second and the result.

Exit codes: 0 reached (or, with ``--no-wait``, planned: the server checked the goal and the robot
drives to it), 1 canceled or aborted (also Ctrl-C before the goal was accepted: nothing to cancel, and an
action server gone from the graph for ``SERVER_GONE_S`` before the goal ended: the graph stopped), 2 rejected or
bad arguments, 3 no such robot or no action server on that domain (``--timeout`` seconds to find it; where none of
the domain's robots is seen by then, up to ``DISCOVERY_GRACE`` more to tell the two apart; or gone, as above, before
it answered the goal). Ctrl-C while waiting
cancels the goal (the robot stops smoothly and holds) and exits 1.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import TYPE_CHECKING, Optional

from mrnav_sim.model.goal_point import point_text, yaw_problem
from mrnav_sim.model.scenario import ROBOT_NAME_RE

if TYPE_CHECKING:  # (imported where used: the message types need the built interfaces)
    from mrnav_msgs.action import NavigateToPose

EXIT_REACHED, EXIT_NOT_REACHED, EXIT_REJECTED, EXIT_NO_SERVER = 0, 1, 2, 3
DESCRIPTION = ("Send one goal to /<robot>/navigate_to_pose of a running mrnav graph; print its feedback (about once "
               "per simulated second) and its result.")
EPILOG = ("exit codes: 0 reached (with --no-wait: planned), 1 canceled or aborted (Ctrl-C cancels the goal), "
          "2 rejected or bad arguments, 3 no such robot or no action server on that domain within --timeout")
LISTED = 12  # robots named at most where the robot asked for has no action server but others have
DISCOVERY_GRACE = 3.0  # [s] more discovery, past --timeout, before saying the domain serves no goals at all (on a busy
#                       machine a large graph's endpoints take seconds to be discovered)
CODE_NAMES = {0: "reached", 1: "rejected", 2: "canceled", 3: "aborted"}
SERVER_GONE_S = 5.0  # [s] of wall clock the action server may be missing from the graph while a goal runs before the
#                     command stops waiting for its result (the graph ended: the result would never come)


def result_line(code: int, reason: str, final_position_error: float, heading_error: Optional[float] = None) -> str:
    """The ``result: ...`` line of a finished goal.

    ``final_position_error`` [m], the robot's distance to the goal at the end: a reached goal's final position
    error [cm], and how far from the goal a canceled or aborted one left the robot [m] (it stopped on the way, so
    it is no error of the tracking; a goal preempted by a newer one did not stop the robot: its distance when the
    newer goal came); a rejected goal never moved the robot, so its distance is left out.
    ``heading_error`` [rad] (final heading minus the goal's yaw, for a goal with a yaw) is shown for a reached goal.
    """
    what = CODE_NAMES.get(int(code), f"code {code}")
    line = f"result: {what}" + (f": {reason}" if reason else "")
    if int(code) in (2, 3) and "a newer goal" in reason and math.isfinite(final_position_error):
        line += f" ({final_position_error:.2f} m from the goal when the newer one came)"
    elif int(code) in (2, 3) and math.isfinite(final_position_error):
        line += f" (stopped {final_position_error:.2f} m from the goal)"
    elif int(code) != 1 and math.isfinite(final_position_error):
        line += f" (final position error {100 * final_position_error:.2f} cm"
        if int(code) == 0 and heading_error is not None and math.isfinite(heading_error):
            line += f", heading error {heading_error:.4f} rad"
        line += ")"
    return line


def feedback_line(robot: str, f: "NavigateToPose.Feedback", canceling: bool = False) -> str:
    """The ``feedback: ...`` line of a feedback message ``f``. Once the server serves the cancel (``f.stopping``) the
    robot stops on the way and the time left is the stop's; ``canceling``: the cancel was sent, so a feedback the
    server sent before it took the cancel (the time left still the way to the goal's) is marked as such."""
    p, q = f.current_pose.pose.position, f.current_pose.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))  # [rad] in (-pi, pi]
    at = f"({p.x:.3f}, {p.y:.3f}) m heading {yaw:.2f} rad"  # (a turn in place shows here)
    if f.stopping:
        line = f"feedback: {robot} at {at}, stopping (canceled) {f.distance_remaining:.3f} m from the goal"
        # (a negative time: the server has not planned the stop yet)
        return line + (f", the stop over in about {f.estimated_time_remaining:.1f} s"
                       if f.estimated_time_remaining >= 0.0 else ", the stop being planned")
    line = (f"feedback: {robot} at {at}, {f.distance_remaining:.3f} m to go, "
            f"about {f.estimated_time_remaining:.1f} s left (t = {f.navigation_time:.1f} s since accepted)")
    return line + (" (sent before the server took the cancel)" if canceling else "")


def make_goal(x: float, y: float, yaw: Optional[float] = None) -> "NavigateToPose.Goal":
    """The action goal for (``x``, ``y``) [m] in the map frame, heading ``yaw`` [rad]; without a yaw the
    orientation is all zero, which the server reads as "no goal heading" (a message's default quaternion is
    w = 1: a heading of 0, which the robot would turn to at the goal)."""
    from mrnav_msgs.action import NavigateToPose
    from mrnav_sim.ros import topics

    goal = NavigateToPose.Goal()
    goal.pose.header.frame_id = topics.MAP_FRAME
    goal.pose.pose.position.x, goal.pose.pose.position.y = float(x), float(y)
    q = goal.pose.pose.orientation
    if yaw is None:
        q.x = q.y = q.z = q.w = 0.0
    else:
        q.x = q.y = 0.0
        q.z, q.w = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
    return goal


def parse_args(argv: Optional[list] = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="mrnav-goal", description=DESCRIPTION, epilog=EPILOG)  # (also python -m ...goal)
    p.add_argument("--robot", required=True, help="robot name (its namespace)")
    p.add_argument("x", type=float, help="goal x [m], frame map")
    p.add_argument("y", type=float, help="goal y [m], frame map")
    p.add_argument("--yaw", type=float, default=None, help="goal heading [rad] (optional)")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)")
    p.add_argument("--no-wait", action="store_true",
                   help="exit once the server has checked the goal: 0 when it is planned (its first feedback), "
                        "2 when refused; 0 with a note when neither came within --timeout")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="wall-clock seconds to find the action server, and with --no-wait to hear of the goal's "
                        "check (default 10)")
    args = p.parse_args(argv)
    for name in ("x", "y", "yaw", "timeout"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            p.error(f"{name} must be finite")
    if args.timeout <= 0:
        p.error("--timeout must be > 0")
    if args.yaw is not None and yaw_problem(args.yaw):
        p.error(yaw_problem(args.yaw))
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        p.error("--domain-id must be in 0..232")
    if not ROBOT_NAME_RE.match(args.robot.strip("/")):  # rclpy would raise on the action's name: a traceback
        p.error(f"--robot {args.robot!r} is not a robot name (a letter, then letters, digits or _, as a scenario's)")
    if args.domain_id is None and env_domain_problem(os.environ.get("ROS_DOMAIN_ID", "")):
        p.error(env_domain_problem(os.environ.get("ROS_DOMAIN_ID", "")))
    return args


def env_domain_problem(text: str) -> Optional[str]:
    """Why ``text``, the value of ``ROS_DOMAIN_ID``, names no domain to use, or None (unset or empty: domain 0):
    rclpy raises on a word, and Fast DDS prints port errors on a domain beyond 232 and the command exited 1."""
    domain = text.strip()
    if domain and not (domain.isdigit() and int(domain) <= 232):
        return (f"ROS_DOMAIN_ID={domain}: must be an integer in 0..232 (the domain an mrnav launcher printed), "
                "or give --domain-id")
    return None


def _wait_result(executor, client, future) -> bool:
    """Spin until ``future`` (the goal's acceptance or result) is done (True), or the action server has been gone
    from the graph for ``SERVER_GONE_S`` (False: a graph that ended never answers; the command waited for ever)."""
    gone_since = None
    while not future.done():
        if client.server_is_ready():
            gone_since = None
        elif gone_since is None:
            gone_since = time.monotonic()
        elif time.monotonic() - gone_since >= SERVER_GONE_S:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def _spin_until(executor, future, deadline: Optional[float] = None) -> bool:
    while not future.done():
        if deadline is not None and time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def _out(text: str) -> None:
    """Print a line to stdout at once; once the reader has gone (``mrnav-goal ... | head -3``), print nothing more
    and carry on: the goal is waited for and its exit code given as without the pipe."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # (Python's own flush at exit would raise again)
        os.close(devnull)


def main(argv: Optional[list] = None) -> int:
    try:
        args = parse_args(argv)
    except SystemExit as exc:  # argparse: exit 2 for bad arguments, 0 for --help
        return int(exc.code or 0)
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context

    from mrnav_msgs.action import NavigateToPose
    from mrnav_sim.ros import topics

    domain = args.domain_id if args.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = Context()
    node = executor = client = None
    _term_as_interrupt()
    try:
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node("mrnav_goal", context=context, start_parameter_services=False)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        name = f"/{args.robot.strip('/')}/{topics.NAVIGATE_ACTION}"
        client = ActionClient(node, NavigateToPose, name)
        return _send(args, executor, client, name, domain, node)
    except KeyboardInterrupt:  # before the goal was accepted (afterwards Ctrl-C cancels it, see _send)
        print("mrnav-goal: interrupted before the goal was accepted: nothing to cancel", file=sys.stderr)
        return EXIT_NOT_REACHED
    finally:
        if client is not None:
            client.destroy()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        if context.ok():
            rclpy.shutdown(context=context)


def _term_as_interrupt() -> None:
    """SIGTERM (``timeout``, ``kill``, a supervisor stopping the command) as Ctrl-C: a goal accepted is canceled, the
    robot stops (it drove on to the goal before)."""
    import signal

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)


def _served_robots(node) -> list:
    """The robots whose ``/<robot>/navigate_to_pose`` action some node of the domain serves (its servers, not the
    clients such as this command's own), sorted."""
    from rclpy.action.graph import get_action_server_names_and_types_by_node

    from mrnav_sim.ros import topics

    suffix = f"/{topics.NAVIGATE_ACTION}"
    names = set()
    for remote, namespace in node.get_node_names_and_namespaces():
        try:
            names.update(n for n, _ in get_action_server_names_and_types_by_node(node, remote, namespace))
        except Exception:  # noqa: BLE001 - a node gone meanwhile: its servers are not listed
            continue
    return sorted(n[1:-len(suffix)] for n in names if n.endswith(suffix) and n.count("/") == 2)


def _served_robots_within(node, executor, grace: float) -> list:
    """:func:`_served_robots`, discovering for up to ``grace`` [s] more while it finds none."""
    until = time.monotonic() + grace
    while True:
        served = _served_robots(node)
        if served or time.monotonic() > until:
            return served
        executor.spin_once(timeout_sec=0.25)


def _send(args: argparse.Namespace, executor, client, name: str, domain: int, node=None) -> int:
    """Find the server, send the goal and follow it (see the module docstring); the exit code."""
    deadline = time.monotonic() + args.timeout
    while not client.server_is_ready():
        if time.monotonic() > deadline:
            served = [] if node is None else _served_robots_within(node, executor, DISCOVERY_GRACE)
            if served:
                listed = ", ".join(served[:LISTED]) + (f" and {len(served) - LISTED} more" if len(served) > LISTED else "")
                print(f"mrnav-goal: no action server {name} on ROS_DOMAIN_ID={domain} after {args.timeout:g} s: no "
                      f"robot {args.robot.strip('/')!r} there; the graph serves goals for {listed}", file=sys.stderr)
                return EXIT_NO_SERVER
            print(f"mrnav-goal: no action server {name} on ROS_DOMAIN_ID={domain} after {args.timeout:g} s "
                  "(no such robot, no mrnav graph on that domain, or a graph that serves no goals: bringup --hold "
                  "parks its robots, --serve serves goals)", file=sys.stderr)
            return EXIT_NO_SERVER
        executor.spin_once(timeout_sec=0.05)
    heard = []  # feedback came: the goal was checked and planned (the server sends none before)
    held: Optional[list] = []  # feedback lines that came before the acceptance was printed (None once it is)
    canceling = []  # Ctrl-C sent the cancel: the robot stops on the way, the time left is the stop's

    def feedback(msg) -> None:
        heard.append(True)
        line = feedback_line(args.robot, msg.feedback, bool(canceling))
        if held is None:
            _out(line)
        else:  # the acceptance's answer can come after the first feedback: printed after the "accepted" line
            held.append(line)

    sent = client.send_goal_async(make_goal(args.x, args.y, args.yaw), feedback_callback=feedback)
    if not _wait_result(executor, client, sent):  # (the acceptance: gone between finding it and the answer)
        print(f"mrnav-goal: the action server {name} went away before it answered {args.robot}'s goal (the graph "
              f"stopped?)", file=sys.stderr)
        return EXIT_NO_SERVER
    handle = sent.result()
    if not handle.accepted:
        print(f"mrnav-goal: goal for {args.robot} not accepted by the server", file=sys.stderr)
        return EXIT_REJECTED
    _out(f"accepted: {args.robot} to {point_text(args.x, args.y)}"
         + (f", yaw {args.yaw:.3f} rad" if args.yaw is not None else ""))
    for line in held:
        _out(line)
    held = None
    result_future = handle.get_result_async()
    try:
        if args.no_wait:  # until the server has checked the goal: planned (feedback) or refused (a result)
            deadline = time.monotonic() + args.timeout
            while not heard and not result_future.done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            if not result_future.done():
                _out("planned: the robot drives to the goal" if heard else
                     f"mrnav-goal: no feedback nor result within {args.timeout:g} s: the goal is accepted, "
                     "not known to be planned")
                return EXIT_REACHED
        if not _wait_result(executor, client, result_future):
            print(f"mrnav-goal: the action server {name} went away before {args.robot}'s goal ended (the graph "
                  f"stopped?): no result", file=sys.stderr)
            return EXIT_NOT_REACHED
    except KeyboardInterrupt:
        canceling.append(True)
        cancel = handle.cancel_goal_async()  # (the request is sent here)
        try:
            _spin_until(executor, cancel, time.monotonic() + 5.0)
            _spin_until(executor, result_future, time.monotonic() + 10.0)
        except KeyboardInterrupt:  # a second Ctrl-C while the robot stops: main's "before accepted" would be wrong
            print(f"mrnav-goal: interrupted again: the cancel of {args.robot}'s goal was sent, its end not waited for",
                  file=sys.stderr)
            return EXIT_NOT_REACHED
        if not result_future.done():
            _out("mrnav-goal: canceled")
            return EXIT_NOT_REACHED
    for _ in range(5):  # feedback sent just before the result may come just after it: print it first
        executor.spin_once(timeout_sec=0.01)
    res = result_future.result().result
    heading_error = None
    if args.yaw is not None:
        q = res.final_pose.pose.orientation
        if q.z or q.w:
            heading_error = math.remainder(2.0 * math.atan2(q.z, q.w) - args.yaw, 2.0 * math.pi)
    _out(result_line(res.code, res.reason, res.final_position_error, heading_error))
    return {0: EXIT_REACHED, 1: EXIT_REJECTED}.get(int(res.code), EXIT_NOT_REACHED)


if __name__ == "__main__":
    sys.exit(main())
