"""One controller node's step, this tree against an earlier revision, side by side on the same samples in one run.

Run: ``.venv/bin/python bench/controller_step.py [--against REV] [--steps N] [--repeat R]``

A lockstep step of a composed graph calls each controller's odometry callback once (``ControllerNode._on_odom``:
the session's update and MERNN step, the wheel command, the status, and, while a bag records, the tracking errors
copied into the container's batch for the recorder). This benchmark builds one controller node of the paper
scenario's robot1 in a child process per code (rclpy, its own ``ROS_DOMAIN_ID``), gives it robot1's planned
reference, and feeds it ``--steps`` odometry samples that follow the reference 2 cm off, calling the callback
directly (no executor, no DDS between the samples), in three cases:

- ``alone``: nobody reads the tracking errors (a run without a bag);
- ``bag``: the container's step bridge batches the node's topics for a bag recorder (a subscription of the
  batch topics in the same process), flushed every 100 samples (a 100-robot step's batch: its publish counted);
- ``echo``: as ``bag``, plus a reader of ``/robot1/tracking_error`` itself (``ros2 topic echo``).

Printed per case and code: microseconds of CPU per step (the fastest of ``--repeat`` runs of ``--steps`` samples;
CPU time of the child's thread, less sensitive to the other sessions' load than wall time), and the load average.
The children alternate which code goes first. The earlier revision's ``src/`` is exported with ``git archive``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from fleet_speed import ROOT, export_or_say  # noqa: E402

CASES = ("alone", "bag", "echo")

CHILD = r"""
import sys, time
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from mrnav_msgs.msg import TrackingErrorBatch, OdometryBatch, WheelVelocitiesBatch, TrackingError
from nav_msgs.msg import Odometry
from mrnav_sim.model.scenario import load_scenario
from mrnav_sim.ros import topics
from mrnav_sim.ros.ros_conversions import time_msg, yaw_quaternion
from mrnav_sim.ros.step_bridge import StepBridge, LANE_TOPICS
from mrnav_planner.planner import plan
from mrnav_planner.planner_node import path_message
from mrnav_controller.controller_node import ControllerNode

case, steps, repeat, scenario = {case!r}, {steps}, {repeat}, {scenario!r}
ROWS = 100  # rows per batch, as a 100-robot graph's step flushes
ctx = Context()
rclpy.init(context=ctx, domain_id={domain})
scn = load_scenario(scenario)
robot = plan(scn).robots[0]
ref = robot.reference
path = path_message(robot)

def make():
    node = ControllerNode("controller", namespace="/" + robot.name, context=ctx, parameter_overrides=[
        Parameter("scenario", Parameter.Type.STRING, scenario), Parameter("robot_name", Parameter.Type.STRING, robot.name),
        Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    node._on_plan(path)
    return node

node = make()
keep = []
bridge = None
if case in ("bag", "echo"):
    host = rclpy.create_node("container", context=ctx)
    bridge = StepBridge.build(host, [("graph", node)], peers=False)
    reader = rclpy.create_node("recorder", context=ctx)
    for batch_type, topic in ((OdometryBatch, LANE_TOPICS["odom"]), (WheelVelocitiesBatch, LANE_TOPICS["wheel_cmd"]),
                              (TrackingErrorBatch, LANE_TOPICS["tracking_error"])):
        keep.append(reader.create_subscription(batch_type, topic, lambda m: None, topics.RECORD))
    if case == "echo":
        keep.append(reader.create_subscription(TrackingError, "/" + robot.name + "/" + topics.TRACKING_ERROR,
                                               lambda m: None, topics.STREAM))
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and (node.err_pub.get_subscription_count() == 0
                                           or (case == "echo" and node.err_pub.get_subscription_count() < 2)):
        time.sleep(0.01)

samples = []
n = min(steps, len(ref.t) - 1)
for k in range(n):
    m = Odometry()
    m.header.stamp = time_msg(float(ref.t[k]))
    m.header.frame_id = "odom"
    m.pose.pose.position.x = float(ref.x[k]) + 0.02
    m.pose.pose.position.y = float(ref.y[k])
    m.pose.pose.orientation = yaw_quaternion(float(ref.yaw[k]))
    m.twist.twist.linear.x = 0.1
    samples.append(m)
best = None
for r in range(repeat):
    node.session.goal_reached = False
    node._last_stamp = None
    if r:  # the same samples again from a fresh node (the recurrent state and the plan's progress start over)
        node.destroy_node()
        node = make()
        if bridge is not None:
            bridge = StepBridge.build(host, [("graph", node)], peers=False)
    t0 = time.thread_time()
    for k, m in enumerate(samples):
        node._on_odom(m)
        if bridge is not None and k % ROWS == ROWS - 1:
            bridge.flush()
    dt = (time.thread_time() - t0) / len(samples)
    best = dt if best is None else min(best, dt)
print("US", 1e6 * best, len(samples))
"""


def run_child(src: Path, case: str, steps: int, repeat: int, domain: int) -> float:
    """CPU microseconds per step of one case with the code under ``src``."""
    code = CHILD.format(case=case, steps=steps, repeat=repeat, domain=domain,
                        scenario=str(ROOT / "config" / "paper_three_robots.yaml"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(src / "src" / p) for p in
                                                      ("mrnav_planner", "mrnav_sim", "mrnav_controller")),
               ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=str(ROOT))
    for line in proc.stdout.splitlines():
        if line.startswith("US "):
            return float(line.split()[1])
    raise RuntimeError(f"child failed ({case}):\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", default="main", help="earlier revision (git rev) [main]")
    ap.add_argument("--steps", type=int, default=400, help="odometry samples per run [400]")
    ap.add_argument("--repeat", type=int, default=5, help="runs per case and code, the fastest kept [5]")
    ap.add_argument("--rounds", type=int, default=2, help="rounds of all cases, alternating which code goes first [2]")
    args = ap.parse_args(argv)
    from bench_args import at_least, refused

    if refused([at_least("--steps", args.steps, 1), at_least("--repeat", args.repeat, 1),
                at_least("--rounds", args.rounds, 1)]):
        return 2
    sys.path.insert(0, str(ROOT / "src" / "mrnav_sim"))
    from mrnav_sim.ros.domain import pick_domain_id

    domain = pick_domain_id()
    with tempfile.TemporaryDirectory() as tmp:
        old = export_or_say(args.against, Path(tmp))
        if old is None:
            return 2
        codes = {args.against: old, "this tree": ROOT}
        got: dict = {}
        for rnd in range(args.rounds):
            for case in CASES:
                names = list(codes) if rnd % 2 == 0 else list(codes)[::-1]
                for name in names:
                    us = run_child(codes[name], case, args.steps, args.repeat, domain)
                    got.setdefault((case, name), []).append(us)
                    print(f"round {rnd + 1} {case:5s} {name:10s} {us:7.1f} us/step", flush=True)
        print(f"\n| case | {args.against} [us/step] | this tree [us/step] | this / {args.against} |\n|---|---|---|---|")
        for case in CASES:
            a, b = min(got[(case, args.against)]), min(got[(case, "this tree")])
            print(f"| {case} | {a:.1f} | {b:.1f} | {b / a:.2f} |")
        print(f"\nmachine: {os.cpu_count()} cores, load average at the end {os.getloadavg()[0]:.1f}; fastest of "
              f"{args.rounds} x {args.repeat} runs of {args.steps} samples per case and code")
    return 0


if __name__ == "__main__":
    sys.exit(main())
