"""The floor of the split graph: a DDS round trip of one step's batches between two processes, beside a step.

A split graph in lockstep (``bringup --only planner,sim`` / ``--only controllers``, step bridge on) crosses the
process boundary twice per step: the simulator's ``mrnav_msgs/OdometryBatch`` to the controllers, their
``mrnav_msgs/WheelVelocitiesBatch`` back. Whatever else a design changes, each step costs at least what one
host's step costs plus that round trip. This benchmark measures the round trip as the graph makes it: two
Python processes with rclpy and Fast DDS (the wheels' default RMW), rclpy's ``EventsExecutor`` spun the way the
container spins it (``spin_once`` with a 50 ms timeout), the bridge topics with their QoS (``topics.STREAM``:
reliable, volatile, depth 100) and batches of the paper mission's size (3 rows, built by the bridge's codecs).
A *ping* process publishes an odometry batch and waits for the *pong* process's command batch (which it sends
from its subscription callback, as a container would after its controllers), ``--rounds`` times:

- on one host (discovery ``LOCALHOST``, as the launcher sets it for a split on one host),
- across the two network namespaces of :mod:`mrnav_sim.launch.netns` (veth pair, ``SUBNET`` discovery, as
  ``--discovery subnet``; removed in every case), root only (left out with the reason otherwise),

and beside them, in the same minutes, the paper mission on one host (``--compose all``, no bag, no figures;
``bench/graph.py``'s run): its mission wall and step time. From these it prints the best split wall any design
of this lockstep can reach here: steps x (one host's step + the round trip's median), and the ratio to one host.

Usage: ``.venv/bin/python bench/dds_floor.py [--rounds 2000] [--repeat 3] [--robots 3] [--no-mission]``
(``--role ping|pong`` is the benchmark's own child processes).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
MATCH_TIMEOUT_S = 60.0
"""[s] a ping process waits for the pong side (discovery both ways) before it gives up (exit 1)."""
ROUND_TIMEOUT_S = 10.0
"""[s] a ping process waits for one answer before it gives up (exit 1)."""


def batches(robots: int):
    """An ``OdometryBatch`` and a ``WheelVelocitiesBatch`` of ``robots`` rows, filled like the simulator's and the
    controllers' messages (names ``robot1``..., stamps, frames, non-zero values), built by the bridge's codecs."""
    from mrnav_msgs.msg import WheelVelocities
    from nav_msgs.msg import Odometry

    from mrnav_sim.ros import topics
    from mrnav_sim.ros.batch_codec import OdometryCodec, WheelVelocitiesCodec

    odom, cmds = OdometryCodec.Rows(), WheelVelocitiesCodec.Rows()
    for i in range(robots):
        name = f"robot{i + 1}"
        o = Odometry()
        o.header.frame_id, o.child_frame_id = topics.MAP_FRAME, topics.base_frame(name)
        o.header.stamp.sec, o.header.stamp.nanosec = 12, 300_000_000
        o.pose.pose.position.x, o.pose.pose.position.y = 1.25 + i, -0.75 * i
        o.pose.pose.orientation.z, o.pose.pose.orientation.w = 0.38268343, 0.92387953
        o.twist.twist.linear.x, o.twist.twist.angular.z = 0.3, -0.2
        odom.add(name, o)
        c = WheelVelocities()
        c.header.stamp, c.header.frame_id = o.header.stamp, topics.base_frame(name)
        c.left, c.right = 0.28, 0.32
        cmds.add(name, c)
    return odom.message(), cmds.message()


def _node(name: str):
    """An rclpy context, node and EventsExecutor of their own (as a container has); SIGTERM/SIGINT set a flag."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from mrnav_sim.ros.node_main import StopFlag, make_executor

    flag = StopFlag()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, flag)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(name, context=context)
    executor = make_executor(context)
    executor.add_node(node)
    return rclpy, context, node, executor, flag


def pong(robots: int) -> int:
    """Answer every odometry batch with a command batch carrying the same header stamp (the round's number)."""
    from mrnav_msgs.msg import OdometryBatch, WheelVelocitiesBatch

    from mrnav_sim.ros import topics
    from mrnav_sim.ros.step_bridge import BRIDGE_TOPICS

    rclpy, context, node, executor, flag = _node("dds_floor_pong")
    _, reply = batches(robots)
    pub = node.create_publisher(WheelVelocitiesBatch, BRIDGE_TOPICS[topics.WHEEL_CMD], topics.STREAM)

    def on_odometry(msg) -> None:
        reply.header.stamp = msg.header.stamp
        pub.publish(reply)

    node.create_subscription(OdometryBatch, BRIDGE_TOPICS[topics.ODOM], on_odometry, topics.STREAM)
    try:
        while not flag.stop and context.ok():
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    return 0


def ping(robots: int, rounds: int, warmup: int) -> int:
    """Send ``warmup`` then ``rounds`` odometry batches, each after the previous answer; print the measured round
    trips [us] as one JSON line on stdout (``{"rtt_us": [...], "bytes": [odom, cmd]}``)."""
    from mrnav_msgs.msg import OdometryBatch, WheelVelocitiesBatch
    from rclpy.serialization import serialize_message

    from mrnav_sim.ros import topics
    from mrnav_sim.ros.step_bridge import BRIDGE_TOPICS

    rclpy, context, node, executor, flag = _node("dds_floor_ping")
    msg, reply = batches(robots)
    got = {"seq": -1}

    def on_command(answer) -> None:
        got["seq"] = answer.header.stamp.sec

    pub = node.create_publisher(OdometryBatch, BRIDGE_TOPICS[topics.ODOM], topics.STREAM)
    sub = node.create_subscription(WheelVelocitiesBatch, BRIDGE_TOPICS[topics.WHEEL_CMD], on_command, topics.STREAM)
    spin = executor.spin_once
    rtt = []
    try:
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0:
            if flag.stop or time.monotonic() > deadline:
                print(f"dds_floor: the pong side was not discovered within {MATCH_TIMEOUT_S:.0f} s", file=sys.stderr)
                return 1
            spin(timeout_sec=0.05)
        for seq in range(warmup + rounds):
            msg.header.stamp.sec = seq
            t0 = time.perf_counter_ns()
            pub.publish(msg)
            resend = time.monotonic() + 0.5  # only in the warm-up: the pong side may not yet match us
            give_up = time.monotonic() + ROUND_TIMEOUT_S
            while got["seq"] != seq:
                if flag.stop or time.monotonic() > give_up:
                    print(f"dds_floor: no answer to round {seq}", file=sys.stderr)
                    return 1
                spin(timeout_sec=0.05)
                if got["seq"] != seq and seq < warmup and time.monotonic() > resend:
                    pub.publish(msg)
                    resend = time.monotonic() + 0.5
            if seq >= warmup:
                rtt.append((time.perf_counter_ns() - t0) / 1000.0)
        print(json.dumps({"rtt_us": rtt, "bytes": [len(serialize_message(msg)), len(serialize_message(reply))]}),
              flush=True)
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    return 0


def ping_pong(hosts, domain: int, discovery: str, robots: int, rounds: int, warmup: int) -> dict:
    """One ping-pong series: pong on side ``b``, ping on side ``a`` of ``hosts`` (namespaces or this host)."""
    env = {k: v for k, v in os.environ.items() if k != "ROS_STATIC_PEERS"}
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE=discovery, PYTHONUNBUFFERED="1")
    me = [sys.executable, str(Path(__file__).resolve()), "--robots", str(robots)]
    pong_proc = subprocess.Popen(hosts.command("b", [*me, "--role", "pong"]), cwd=REPO, env=env)
    try:
        out = subprocess.run(hosts.command("a", [*me, "--role", "ping", "--rounds", str(rounds), "--warmup",
                                                 str(warmup)]), cwd=REPO, env=env, capture_output=True, text=True,
                             timeout=MATCH_TIMEOUT_S + ROUND_TIMEOUT_S * 2 + rounds * 0.05)
    finally:
        pong_proc.send_signal(signal.SIGTERM)
        try:
            pong_proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pong_proc.kill()
            pong_proc.wait()
    if out.returncode != 0:
        raise RuntimeError(f"ping exited {out.returncode}: {out.stderr.strip()[-600:]}")
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    rtt = np.asarray(doc["rtt_us"])
    return {"n": rtt.size, "median_us": float(np.median(rtt)), "p90_us": float(np.percentile(rtt, 90)),
            "p99_us": float(np.percentile(rtt, 99)), "min_us": float(rtt.min()), "bytes": doc["bytes"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--role", choices=("ping", "pong"), help=argparse.SUPPRESS)
    ap.add_argument("--rounds", type=int, default=2000, help="measured round trips per series (>= 1)")
    ap.add_argument("--warmup", type=int, default=200, help="round trips before the measured ones")
    ap.add_argument("--robots", type=int, default=3, help="rows per batch (the paper mission: 3)")
    ap.add_argument("--repeat", type=int, default=3, help="series of each case, rotated in order")
    ap.add_argument("--no-mission", action="store_true", help="leave out the one-host paper mission runs")
    args = ap.parse_args()
    if args.rounds < 1 or args.warmup < 0 or args.robots < 1 or args.repeat < 1:
        print("dds_floor: --rounds, --robots and --repeat must be >= 1, --warmup >= 0", file=sys.stderr)
        return 2
    if args.role == "pong":
        return pong(args.robots)
    if args.role == "ping":
        return ping(args.robots, args.rounds, args.warmup)

    sys.path.insert(0, str(REPO / "bench"))
    from graph import _SameHost, run_bringup

    from mrnav_sim.launch.netns import TwoHosts, unavailable_reason
    from mrnav_sim.ros.domain import pick_domain_id, release_domain_id

    reason = unavailable_reason()
    if reason is not None:
        print(f"... two namespaces left out: {reason}", file=sys.stderr)
    cases = [("one host (loopback / shared memory, LOCALHOST)", False)] + ([] if reason else [
        ("two network namespaces (veth, SUBNET)", True)])
    if not args.no_mission:
        cases.append(("paper mission, one host (--compose all, no bag)", None))
    paper = REPO / "config/paper_three_robots.yaml"
    results: dict[str, list] = {label: [] for label, _ in cases}
    loads = []
    with tempfile.TemporaryDirectory(prefix="mrnav-floor-") as tmp:
        for rep in range(args.repeat):
            shift = rep % len(cases)
            for label, namespaces in cases[shift:] + cases[:shift]:
                if namespaces is None:
                    res = run_bringup(paper, Path(tmp) / f"paper-{rep}", False, "events", ("--compose", "all"),
                                      bag=False)
                    if res["code"] != 0:
                        print(res["tail"], file=sys.stderr)
                        return 1
                    results[label].append(res)
                    figure = f"mission {res['mission_wall_s']:.3f} s, {res['round_trip_ms']:.3f} ms per step"
                else:
                    domain = pick_domain_id()
                    with (TwoHosts() if namespaces else _SameHost()) as hosts:
                        res = ping_pong(hosts, domain, "SUBNET" if namespaces else "LOCALHOST", args.robots,
                                        args.rounds, args.warmup)
                    release_domain_id(domain)  # (a fresh one each repeat: a process never picks one it holds)
                    results[label].append(res)
                    figure = f"median {res['median_us']:.0f} us, p90 {res['p90_us']:.0f} us over {res['n']} round trips"
                loads.append(os.getloadavg()[0])
                print(f"... {rep + 1}/{args.repeat} {label}: {figure}, load {loads[-1]:.1f}", file=sys.stderr,
                      flush=True)
    print(f"\nmachine: {os.cpu_count()} cores, load average {min(loads):.1f} to {max(loads):.1f} during the runs; "
          f"batches of {args.robots} rows, {args.rounds} round trips per series\n")
    print("| round trip of one step's batches | median [ms] | p90 [ms] | p99 [ms] | min [ms] | bytes (odometry / commands) |")
    print("|---|---|---|---|---|---|")
    for label, namespaces in cases:
        for r in results[label] if namespaces is not None else []:
            print(f"| {label} | {r['median_us'] / 1e3:.3f} | {r['p90_us'] / 1e3:.3f} | {r['p99_us'] / 1e3:.3f} | "
                  f"{r['min_us'] / 1e3:.3f} | {r['bytes'][0]} / {r['bytes'][1]} |")
    if args.no_mission:
        return 0
    missions = results[cases[-1][0]]
    walls = np.array([r["mission_wall_s"] for r in missions])
    steps = round(missions[0]["sim_s"] / 0.1)
    step_ms = float(np.median(walls)) * 1e3 / steps
    print(f"\nPaper mission on one host: mission wall {', '.join(f'{w:.3f}' for w in walls)} s ({steps} steps; median "
          f"{step_ms:.3f} ms per step).\n")
    print("| split over | round trip, median of the series [ms] | best split step [ms] | best split wall [s] | "
          "best ratio to one host | 1.5x reachable |")
    print("|---|---|---|---|---|---|")
    for label, namespaces in cases[:-1]:
        rtt_ms = float(np.median([r["median_us"] for r in results[label]])) / 1e3
        best = step_ms + rtt_ms
        print(f"| {label} | {rtt_ms:.3f} | {best:.3f} | {best * steps / 1e3:.3f} | {best / step_ms:.2f}x | "
              f"{'yes' if best <= 1.5 * step_ms else 'no'} (needs a round trip <= {0.5 * step_ms:.3f} ms) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
