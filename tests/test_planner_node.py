"""planner_node as a real process: latched Paths reach a subscriber started after publication."""
from __future__ import annotations

import json
import math
import queue
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

CONFIG = Path(__file__).resolve().parents[1] / "config"
DATA = Path(__file__).parent / "data" / "planner"


class _LineReader:
    """Reads a process's stream on a thread, so that waiting for a line can time out (a blocking
    ``readline`` cannot: it waits for a line however long the process stays silent)."""

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self._queue.put(line)
        self._queue.put(None)  # end of stream

    def wait_for(self, needle: str, timeout: float = 60.0) -> None:
        """Return once a line containing ``needle`` was read; AssertionError after ``timeout`` [s] or at EOF."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._queue.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                self._queue.put(None)
                break
            self.lines.append(line)
            if needle in line:
                return
        raise AssertionError(f"{needle!r} not seen within {timeout} s; output:\n{''.join(self.lines)}")

    def rest(self, timeout: float = 20.0) -> str:
        """Everything read, up to the end of the stream (waits at most ``timeout`` [s] for it)."""
        self._thread.join(timeout)
        while not self._queue.empty():
            line = self._queue.get()
            if line is not None:
                self.lines.append(line)
        return "".join(self.lines)


def _interrupt(proc: subprocess.Popen, reader: _LineReader) -> str:
    """SIGINT to the node's process, its exit awaited (killed after 20 s, then TimeoutExpired); all it printed."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return reader.rest()


def test_line_reader_times_out_on_a_silent_process(python_exe):
    # A process that prints nothing and lives on: the wait must end after its timeout, not hang.
    proc = subprocess.Popen([python_exe, "-c", "import time; time.sleep(60)"], stderr=subprocess.PIPE, text=True)
    try:
        start = time.monotonic()
        with pytest.raises(AssertionError, match="not seen within 0.5 s"):
            _LineReader(proc.stderr).wait_for("never", timeout=0.5)
        assert time.monotonic() - start < 30.0  # a hang guard, not a timing claim
    finally:
        proc.kill()
        proc.wait()


def test_late_subscriber_receives_latched_plans(tmp_path, ros_env, python_exe, rclpy_context):
    import rclpy
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from mrnav_sim.ros import topics
    from mrnav_sim.model.scenario import load_scenario

    scenario_file = CONFIG / "paper_three_robots.yaml"
    report = tmp_path / "report.json"
    proc = subprocess.Popen([python_exe, "-m", "mrnav_planner.planner_node", "--ros-args",
                             "-p", f"scenario:={scenario_file}", "-p", f"report_file:={report}", "-p", "seed:=3"],
                            env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    reader = _LineReader(proc.stderr)
    try:
        reader.wait_for("published 3 plan(s)")
        assert any("planning 3 robot(s)" in line for line in reader.lines), "the node says what it works on"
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
        rest = _interrupt(proc, reader)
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


def test_scenario_map_is_published_on_map_latched(tmp_path, ros_env, python_exe, rclpy_context):
    """A scenario with a ``map`` (config/lab_map.yaml): the planner publishes it on /map, latched, as a
    map_server would, for RViz's Map display; the obstacle markers are the map's blocked cells."""
    from nav_msgs.msg import OccupancyGrid
    from rclpy.executors import SingleThreadedExecutor
    from visualization_msgs.msg import MarkerArray
    import numpy as np
    import rclpy

    from mrnav_sim.model.scenario import load_scenario
    from mrnav_sim.ros import topics

    scenario_file = CONFIG / "lab_map.yaml"
    proc = subprocess.Popen([python_exe, "-m", "mrnav_planner.planner_node", "--ros-args",
                             "-p", f"scenario:={scenario_file}"],
                            env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    reader = _LineReader(proc.stderr)
    try:
        reader.wait_for("published 4 plan(s)", timeout=120.0)
        node = rclpy.create_node("map_listener", context=rclpy_context)
        grids, markers = [], []
        node.create_subscription(OccupancyGrid, topics.MAP, grids.append, topics.LATCHED)
        node.create_subscription(MarkerArray, topics.OBSTACLES, markers.append, topics.LATCHED)
        ex = SingleThreadedExecutor(context=rclpy_context)
        ex.add_node(node)
        deadline = time.monotonic() + 30.0
        while (not grids or not markers) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        scn = load_scenario(scenario_file)
        assert grids and markers
        grid = grids[0]
        assert grid.header.frame_id == "map" and (grid.info.width, grid.info.height) == (120, 80)
        assert np.array_equal(np.asarray(grid.data).reshape(80, 120), scn.occupancy.values)
        assert len(markers[0].markers) == len(scn.obstacles) == 9
        ex.shutdown()
        node.destroy_node()
    finally:
        rest = _interrupt(proc, reader)
    assert proc.returncode == 0
    assert "Traceback" not in rest
