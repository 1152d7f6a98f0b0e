"""The live-fleet part of ``bench/graph.py``: goal-to-new-plan latency and a task-list run.

* *Latency*: ``bringup --serve`` (lockstep, no bag) on the open map of ``bench/graph.py`` with N robots; once
  the scenario's mission is over, goals are sent one after the other through ``/<robot>/navigate_to_pose``
  to robots spread over the fleet; the latency is the wall time from the action server's acceptance
  (the client's accept response) to the robot's new ``/<robot>/plan`` received, as a client sees it
  (it includes the pause of simulated time, the re-planning and the plan's delivery). The planner's
  own re-planning time is read from its log ("planned in X ms").
* *Task list*: ``bringup --tasks`` with every robot of the open map given ``tasks_per_robot`` tasks back
  and forth along its lane; wall time, real-time factor, tasks reached, contacts.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]


def _lane_goals(doc: dict, k: int) -> list:
    """Goal k of each robot: alternately 2.5 m from the right wall and 2.5 m from the left one, in its lane."""
    width = doc["workspace"]["xmax"]
    x = width - 2.5 if k % 2 == 0 else 2.5
    return [(r["name"], [x, float(r["goal"][1])]) for r in doc["robots"]]


def latency(doc: dict, tmp: Path, domain: int, goals: int = 6, timeout: float = 300.0) -> dict:
    """Goal-to-new-plan latencies [ms] of ``goals`` goals on a served fleet of scenario ``doc``."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context

    from mrnav_msgs.action import NavigateToPose
    from mrnav_msgs.msg import ControllerStatus
    from nav_msgs.msg import Path as PathMsg

    from mrnav_sim.ros import topics

    scenario = tmp / f"{doc['name']}.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    out = tmp / f"live-{doc['name']}"
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    log = open(tmp / f"live-{doc['name']}.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "mrnav_sim.bringup", "--scenario", str(scenario), "--out", str(out),
                             "--serve", "--no-bag", "--no-plots", "--quiet", "--domain-id", str(domain),
                             "--timeout", str(timeout)], cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("bench_live", context=ctx)
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    names = [r["name"] for r in doc["robots"]]
    status, plans = {}, {n: [] for n in names}
    for n in names:
        node.create_subscription(ControllerStatus, f"/{n}/controller_status", lambda m, n=n: status.__setitem__(n, m),
                                 topics.LATCHED)
        node.create_subscription(PathMsg, f"/{n}/plan", lambda m, n=n: plans[n].append(time.perf_counter()),
                                 topics.LATCHED)
    pick = [names[int(i)] for i in np.linspace(0, len(names) - 1, min(goals, len(names)))]
    clients = {n: ActionClient(node, NavigateToPose, f"/{n}/navigate_to_pose") for n in pick}

    def spin_until(pred, limit):
        end = time.monotonic() + limit
        while not pred():
            if time.monotonic() > end or proc.poll() is not None:
                raise RuntimeError("bringup ended or hung: " + (tmp / f"live-{doc['name']}.log").read_text()[-600:])
            ex.spin_once(timeout_sec=0.01)

    lat, results = [], []
    try:
        spin_until(lambda: len(status) == len(names) and all(s.state == ControllerStatus.GOAL_REACHED
                                                             for s in status.values()), timeout)
        goal_of = dict(_lane_goals(doc, 1))
        for n in pick:
            goal = NavigateToPose.Goal()
            goal.pose.header.frame_id = "map"
            goal.pose.pose.position.x, goal.pose.pose.position.y = goal_of[n]
            goal.pose.pose.orientation.w = 0.0  # no goal heading
            spin_until(clients[n].server_is_ready, 30)
            before = len(plans[n])
            sent = clients[n].send_goal_async(goal)
            spin_until(sent.done, 30)
            accepted = time.perf_counter()
            result = sent.result().get_result_async()
            spin_until(lambda: len(plans[n]) > before or result.done(), 60)
            if len(plans[n]) > before:
                lat.append(1000.0 * (plans[n][-1] - accepted))
            spin_until(result.done, timeout)
            results.append(int(result.result().result.code))
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    planner = [float(x) for x in re.findall(r"planned in (\d+) ms", "\n".join(
        p.read_text(errors="replace") for p in (out / "logs").glob("*.log")))]
    return {"robots": len(names), "latency_ms": lat, "planner_ms": planner,
            "reached": sum(c == NavigateToPose.Result.REACHED for c in results), "goals": len(results)}


def task_run(doc: dict, tmp: Path, tasks_per_robot: int = 5, timeout: float = 600.0) -> dict:
    """A ``bringup --tasks`` run: every robot ``tasks_per_robot`` tasks back and forth along its lane."""
    scenario = tmp / f"{doc['name']}.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    tasks = [{"robot": name, "goal": goal} for k in range(tasks_per_robot) for name, goal in _lane_goals(doc, k)]
    path = tmp / f"tasks-{doc['name']}.yaml"
    path.write_text(yaml.safe_dump(tasks))
    out = tmp / f"tasks-{doc['name']}"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "mrnav_sim.bringup", "--scenario", str(scenario), "--tasks", str(path),
                           "--out", str(out), "--no-bag", "--no-plots", "--quiet", "--timeout", str(timeout)],
                          cwd=REPO, capture_output=True, text=True)
    total = time.perf_counter() - t0
    m = json.loads((out / "metrics.json").read_text()) if (out / "metrics.json").exists() else {}
    return {"code": proc.returncode, "total_s": total, "tasks": len(tasks),
            "reached": sum(t["reached"] for t in m.get("tasks", [])), "sim_s": m.get("sim_time_s", float("nan")),
            "wall_s": m.get("wall_time_s", float("nan")), "rtf": m.get("real_time_factor") or float("nan"),
            "collisions": len(m.get("collisions", [])), "tail": (proc.stdout + proc.stderr)[-800:]}


def live_table(open_map, sizes: list, tmp: Path, task_robots: int = 10, tasks_per_robot: int = 5) -> list:
    """The markdown lines of the live-fleet table (``open_map(n, seed)`` builds the scenarios)."""
    from mrnav_sim.ros.domain import pick_domain_id, release_domain_id

    lines = ["| case | robots | goals reached | goal-to-plan latency, median / max [ms] | "
             "planner's re-plan, median / max [ms] |", "|---|---|---|---|---|"]
    for n in sizes:
        domain = pick_domain_id()
        r = latency(open_map(n, seed=n), tmp, domain)
        release_domain_id(domain)  # (a fresh one each size: a process never picks one it holds)
        lat, pl = np.array(r["latency_ms"] or [np.nan]), np.array(r["planner_ms"] or [np.nan])
        lines.append(f"| served fleet, open map | {n} | {r['reached']}/{r['goals']} | {np.median(lat):.0f} / "
                     f"{np.max(lat):.0f} | {np.median(pl):.0f} / {np.max(pl):.0f} |")
        print(f"... live latency, {n} robots: {r['latency_ms']}", file=sys.stderr, flush=True)
    t = task_run(open_map(task_robots, seed=task_robots), tmp, tasks_per_robot)
    print(f"... task list: exit {t['code']}, {t['total_s']:.1f} s", file=sys.stderr, flush=True)
    if t["code"] != 0:
        print(t["tail"], file=sys.stderr)
    lines += ["", "| task list | exit | tasks reached | contacts | simulated [s] | mission wall [s] | real-time factor | "
              "whole command [s] |", "|---|---|---|---|---|---|---|---|",
              f"| open map, {task_robots} robots x {tasks_per_robot} tasks | {t['code']} | {t['reached']}/{t['tasks']} | "
              f"{t['collisions']} | {t['sim_s']:.1f} | {t['wall_s']:.1f} | {t['rtf']:.1f} | {t['total_s']:.1f} |"]
    return lines
