"""planner_node as a real process: latched Paths reach a subscriber started after publication."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import time
from pathlib import Path

import pytest

CONFIG = Path(__file__).resolve().parents[1] / "config"
DATA = Path(__file__).parent / "data" / "planner"


def _wait_for_line(proc, needle: str, timeout: float = 60.0) -> list[str]:
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        lines.append(line)
        if needle in line:
            return lines
    raise AssertionError(f"{needle!r} not seen; output:\n{''.join(lines)}")


def test_late_subscriber_receives_latched_plans(tmp_path, ros_env, python_exe, rclpy_context):
    import rclpy
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from mrnav_sim import topics
    from mrnav_sim.scenario import load_scenario

    scenario_file = CONFIG / "paper_three_robots.yaml"
    report = tmp_path / "report.json"
    proc = subprocess.Popen([python_exe, "-m", "mrnav_planner.planner_node", "--ros-args",
                             "-p", f"scenario:={scenario_file}", "-p", f"report_file:={report}", "-p", "seed:=3"],
                            env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        seen = _wait_for_line(proc, "published 3 plan(s)")
        assert any("planning 3 robot(s)" in line for line in seen), "the node says what it works on"
        # only now create the subscriber: transient-local durability must deliver the old messages
        node = rclpy.create_node("late_listener", context=rclpy_context)
        got: dict = {}
        for name in ("robot1", "robot2", "robot3"):
            node.create_subscription(PathMsg, f"/{name}/plan", lambda m, n=name: got.__setitem__(n, m),
                                     topics.LATCHED)
        markers = []
        node.create_subscription(MarkerArray, topics.OBSTACLES, markers.append, topics.LATCHED)
        progress = []
        node.create_subscription(String, topics.PLANNER_PROGRESS, lambda m: progress.append(m.data), topics.LATCHED)
        ex = SingleThreadedExecutor(context=rclpy_context)
        ex.add_node(node)
        deadline = time.monotonic() + 30.0
        while (len(got) < 3 or not markers or not progress) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        assert set(got) == {"robot1", "robot2", "robot3"}
        assert progress == ["done: 3 plan(s)"]  # the latched last progress line
        scn = load_scenario(scenario_file)
        doc = json.loads(report.read_text())
        assert doc["seed"] == 3 and len(doc["robots"]) == 3
        for entry, task in zip(doc["robots"], scn.robots):
            msg = got[task.name]
            assert msg.header.frame_id == "map"
            assert all(p.header.frame_id == "map" for p in msg.poses)
            first, last = msg.poses[0].pose.position, msg.poses[-1].pose.position
            assert math.isclose(first.x, task.start[0], abs_tol=1e-9) and math.isclose(first.y, task.start[1],
                                                                                        abs_tol=1e-9)
            assert math.isclose(last.x, task.goal[0], abs_tol=1e-9) and math.isclose(last.y, task.goal[1],
                                                                                     abs_tol=1e-9)
            assert len(msg.poses) == len(entry["reference"]["t"])
            stamps = [p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec for p in msg.poses]
            assert stamps[0] == pytest.approx(entry["start_delay_s"], abs=1e-6)
            assert all(b - a == pytest.approx(scn.sample_time, abs=1e-6) for a, b in zip(stamps, stamps[1:]))
            q = msg.poses[5].pose.orientation
            assert math.isclose(2 * math.atan2(q.z, q.w), entry["reference"]["yaw"][5], abs_tol=1e-5)
        assert len(markers[0].markers) == len(scn.obstacles)
        ex.shutdown()
        node.destroy_node()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            rest = proc.communicate(timeout=20)[1]
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert proc.returncode == 0
    assert "Traceback" not in rest


def test_node_exits_nonzero_on_impossible_or_invalid_scenario(tmp_path, ros_env, python_exe):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n")
    for scenario, code in ((DATA / "enclosed_goal.yaml", 3), (bad, 2)):
        proc = subprocess.run([python_exe, "-m", "mrnav_planner.planner_node", "--ros-args",
                               "-p", f"scenario:={scenario}"], env=ros_env, capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == code, proc.stderr
        assert "Traceback" not in proc.stderr
        assert "published" not in proc.stderr
