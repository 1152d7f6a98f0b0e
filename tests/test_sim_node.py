"""The simulator node as a real process on a private ROS domain: odometry, lockstep, deadlines, watchdog."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
import yaml

from mrnav_msgs.msg import FleetStep, FleetStepBatch, SimStatus, WheelVelocities
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from rclpy.node import Node

from mrnav_sim.ros import topics
from mrnav_sim.ros.ros_conversions import quaternion_yaw, time_msg as stamp_msg, time_seconds
from rosutil import NodeProcess, make_executor, params, spin_until

T = 0.1


@pytest.fixture
def scenario_file(tmp_path):
    doc = {"name": "one-robot", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 10.0},
           "sample_time": T, "robots": [{"name": "rover", "start": [2.0, 3.0, 0.5], "goal": [8.0, 8.0]}]}
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


class Driver(Node):
    """Test node: records odometry and status, answers each odometry sample with ``self.command``."""

    def __init__(self, context):
        super().__init__("sim_test_driver", context=context)
        self.odom: list[tuple[float, float, np.ndarray, float]] = []  # (stamp, wall, pose, v)
        self.status: list[SimStatus] = []
        self.clock: list[float] = []
        self.command: tuple[float, float] | None = None
        self.answer_until = math.inf  # stop answering once the odometry stamp reaches this [s]
        self.frame_id = topics.base_frame("rover")
        self.pub = self.create_publisher(WheelVelocities, "/rover/wheel_cmd", topics.STREAM)
        self.create_subscription(Odometry, "/rover/odom", self._on_odom, topics.STREAM)
        self.create_subscription(SimStatus, topics.SIM_STATUS, self.status.append, topics.STREAM)
        self.create_subscription(Clock, "/clock", lambda m: self.clock.append(time_seconds(m.clock)), 10)
        self.steps: list[FleetStep] = []
        self.create_subscription(FleetStep, topics.FLEET_STEP, self.steps.append, topics.RECORD)
        self.batches: list[FleetStepBatch] = []
        self.create_subscription(FleetStepBatch, topics.FLEET_STEPS, self.batches.append, topics.RECORD)

    def _on_odom(self, msg: Odometry) -> None:
        stamp = time_seconds(msg.header.stamp)
        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, quaternion_yaw(p.orientation)])
        self.odom.append((stamp, time.monotonic(), pose, msg.twist.twist.linear.x))
        assert msg.header.frame_id == "map" and msg.child_frame_id == "rover/base_link"
        if self.command is not None and stamp < self.answer_until - 1e-9:
            cmd = WheelVelocities(left=self.command[0], right=self.command[1])
            cmd.header.stamp = msg.header.stamp
            cmd.header.frame_id = self.frame_id
            self.pub.publish(cmd)

    def last_stamp(self) -> float:
        return self.odom[-1][0] if self.odom else -1.0


def start_sim(python_exe, ros_env, scenario_file, tmp_path, driver=None, ex=None, **extra):
    """Start sim_node; with a driver, wait until both sides are discovered and trigger the start service."""
    from std_srvs.srv import Trigger

    sim = NodeProcess(python_exe, "mrnav_sim.sim.sim_node",
                      params(**{"scenario": scenario_file, "autostart": driver is None, "idle_period": 0.05, **extra}), ros_env,
                      tmp_path / "sim.log")
    if driver is None:
        return sim
    try:
        client = driver.create_client(Trigger, topics.SIM_START_SERVICE)
        spin_until(ex, lambda: driver.clock and driver.pub.get_subscription_count() >= 1
                   and driver.count_publishers("/rover/odom") >= 1, 30, "discovery")
        spin_until(ex, client.service_is_ready, 30, "the start service")
        started = []

        def try_start():
            future = client.call_async(Trigger.Request())
            spin_until(ex, future.done, 10, "the start service answer")
            started.append(future.result().success)
            return started[-1]

        spin_until(ex, try_start, 30, "a successful start")
        driver.odom.clear()
        driver.status.clear()
    except BaseException:
        sim.stop()
        raise
    return sim


def test_constant_wheels_follow_closed_form_arc(rclpy_context, python_exe, ros_env, scenario_file, tmp_path):
    driver = Driver(rclpy_context)
    driver.command = (0.25, 0.35)  # v = 0.3 m/s, omega = 0.5 rad/s
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, max_sim_time=6.0)
    try:
        spin_until(ex, lambda: driver.last_stamp() >= 6.0 - 1e-9, 60, "60 steps of odometry")
        spin_until(ex, lambda: driver.clock and max(driver.clock) >= 6.0 - 1e-9, 30, "/clock at 6 s")
        # The batched records of the last steps come with the next status (the simulator idles at max_sim_time).
        spin_until(ex, lambda: any(b.steps and b.steps[-1].step == 59 for b in driver.batches), 30,
                   "the batch with the last step record")
    finally:
        code = sim.stop()
    assert code == 0, sim.output()
    # Discrete circle of Eqs. 1-3: radius v T / (2 sin(omega T / 2)) around the closed-form centre.
    v, omega, theta0 = 0.3, 0.5, 0.5
    radius = v * T / (2 * math.sin(omega * T / 2))
    center = np.array([2.0, 3.0]) + radius * np.array([-math.sin(theta0 + omega * T / 2),
                                                        math.cos(theta0 + omega * T / 2)])
    stamps = [s for s, _, _, _ in driver.odom]
    moved = [(s, pose) for s, _, pose, _ in driver.odom if s > 0]
    assert len(moved) >= 50
    for s, pose in moved:
        k = round(s / T)
        assert np.hypot(*(pose[:2] - center)) == pytest.approx(radius, abs=1e-6)
        assert math.remainder(pose[2] - (theta0 + k * omega * T), 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    # Lockstep: stamps advance by exactly T, none skipped (a step may be re-sent if its answer is late).
    steps = [round(s / T) for s in stamps]
    assert np.all(np.diff(steps) >= 0)
    assert sorted(set(steps)) == list(range(steps[0], steps[-1] + 1))
    # /clock carries the same simulated time.
    assert driver.clock and max(driver.clock) == pytest.approx(6.0)
    # No deadline was missed while the driver answered every step.
    assert list(driver.status[-1].missed_deadlines) == [0]
    # The step records carry the same poses as the odometry, and the commands that were applied.
    odom_by_step = {round(s / T): pose for s, _, pose, _ in driver.odom}
    assert len(driver.steps) >= 50
    checked = [rec for rec in driver.steps if rec.step in odom_by_step]
    assert len(checked) >= 50
    for rec in checked:
        assert rec.robot_names == ["rover"]
        np.testing.assert_allclose([rec.x[0], rec.y[0]], odom_by_step[rec.step][:2], atol=1e-12)
        assert (rec.left_cmd[0], rec.right_cmd[0]) == (0.25, 0.35)
        assert (rec.left_applied[0], rec.right_applied[0]) == (0.25, 0.35)
    # /mrnav/fleet_steps carries every one of those records, once, in order, at most status_every (10) per batch.
    batched = [rec for b in driver.batches for rec in b.steps]
    assert [rec.step for rec in batched] == list(range(60))
    assert all(1 <= len(b.steps) <= 10 for b in driver.batches)
    assert len(driver.batches) < 60 // 2
    per_step = {rec.step: rec for rec in driver.steps}
    assert len(per_step) == 60
    assert all(rec == per_step[rec.step] for rec in batched)


def test_pause_at_holds_the_step_back_until_start_and_changes_nothing(rclpy_context, python_exe, ros_env,
                                                                      scenario_file, tmp_path):
    from std_srvs.srv import Trigger

    driver = Driver(rclpy_context)
    driver.command = (0.25, 0.35)  # the closed-form arc of the test above
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, pause_at=3.0, max_sim_time=4.0)
    try:
        spin_until(ex, lambda: any(not st.running and st.step == 30 for st in driver.status), 60,
                   "the simulator to pause at step 30")
        # Paused: the odometry of step 30 is held back; /clock stands at 3.0 s while time is republished.
        assert driver.last_stamp() == pytest.approx(2.9)
        n_clock = len(driver.clock)
        spin_until(ex, lambda: len(driver.clock) >= n_clock + 3, 30, "/clock while paused")
        assert max(driver.clock) == pytest.approx(3.0) and driver.last_stamp() == pytest.approx(2.9)
        client = driver.create_client(Trigger, topics.SIM_START_SERVICE)
        future = client.call_async(Trigger.Request())
        spin_until(ex, future.done, 30, "the start service to resume")
        assert future.result().success and "resumed at t = 3.0 s" in future.result().message
        spin_until(ex, lambda: driver.last_stamp() >= 4.0 - 1e-9, 60, "odometry up to 4 s")
    finally:
        code = sim.stop()
    assert code == 0, sim.output()
    assert "simulated time paused at t = 3.000 s (step 30" in sim.output()
    # Every step, none lost to the pause (the first few may pass before the driver's record starts), and the
    # poses on the closed-form arc as without it.
    steps = sorted({round(st / T) for st, _, _, _ in driver.odom})
    assert steps[0] < 30 and steps == list(range(steps[0], 41))
    v, omega, theta0 = 0.3, 0.5, 0.5
    radius = v * T / (2 * math.sin(omega * T / 2))
    center = np.array([2.0, 3.0]) + radius * np.array([-math.sin(theta0 + omega * T / 2),
                                                        math.cos(theta0 + omega * T / 2)])
    for st, _, pose, _ in driver.odom:
        assert np.hypot(*(pose[:2] - center)) == pytest.approx(radius, abs=1e-6)
        assert math.remainder(pose[2] - (theta0 + round(st / T) * omega * T), 2 * math.pi) == pytest.approx(0, abs=1e-6)
    assert list(driver.status[-1].missed_deadlines) == [0]


def test_lockstep_waits_for_commands_and_counts_missed_deadline(rclpy_context, python_exe, ros_env, scenario_file,
                                                                tmp_path):
    driver = Driver(rclpy_context)
    ex = make_executor(rclpy_context, driver)
    deadline = 1.5
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, command_deadline=deadline, watchdog_timeout=5.0,
                    status_every=1)
    try:
        # Nobody answers: the simulator must not advance before the deadline, then count one miss per step.
        spin_until(ex, lambda: driver.last_stamp() >= 0.3 - 1e-9, 30, "three missed steps")
        first = {round(s / T): wall for s, wall, _, _ in reversed(driver.odom)}
        assert first[2] - first[1] >= deadline * 0.9
        assert first[3] - first[2] >= deadline * 0.9
        spin_until(ex, lambda: driver.status and driver.status[-1].missed_deadlines[0] >= 2, 10, "missed count")
        # The robot held zero speed through the missed steps.
        np.testing.assert_allclose(driver.odom[-1][2], [2.0, 3.0, 0.5], atol=1e-12)
        # Once commands flow, it moves again at lockstep pace.
        driver.command = (0.2, 0.2)
        target = driver.last_stamp() + 1.0
        spin_until(ex, lambda: driver.last_stamp() >= target, 30, "steps answered by the driver")
        assert driver.odom[-1][2][0] > 2.0
    finally:
        code = sim.stop()
    assert code == 0, sim.output()
    assert "no command for step 0" in sim.output()


def test_lockstep_waits_past_the_deadline_for_a_controller_still_on_the_graph(rclpy_context, python_exe, ros_env,
                                                                               scenario_file, tmp_path):
    driver = Driver(rclpy_context)
    driver.command = (0.2, 0.2)
    driver.answer_until = 0.5  # answer steps 0..4, then stay silent (its publisher stays on the graph)
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, command_deadline=0.2,
                    lockstep_wait_limit=60.0, watchdog_timeout=5.0, status_every=1)
    try:
        # Well past the 0.2 s deadline the simulator still waits on step 5 (it says so) instead of missing it.
        spin_until(ex, lambda: "for the command of rover for step 5" in sim.output(), 60, "the wait to be logged")
        assert driver.last_stamp() == pytest.approx(0.5)
        # The late answer is taken as if it had come at once: no miss, and the run goes on.
        driver.answer_until = math.inf
        cmd = WheelVelocities(left=0.2, right=0.2)
        cmd.header.stamp = stamp_msg(0.5)
        cmd.header.frame_id = driver.frame_id
        driver.pub.publish(cmd)
        spin_until(ex, lambda: driver.last_stamp() >= 1.5 - 1e-9, 60, "steps after the late answer")
        spin_until(ex, lambda: driver.status and driver.status[-1].step >= 15, 30, "a status after them")
        assert list(driver.status[-1].missed_deadlines) == [0]
        # Every step drove at 0.2 m/s along the start heading: 0.02 m per step.
        for st, _, pose, _ in driver.odom:
            assert math.dist(pose[:2], (2.0, 3.0)) == pytest.approx(0.02 * round(st / T), abs=1e-9)
    finally:
        code = sim.stop()
    assert code == 0, sim.output()


def test_parked_realtime_paces_a_parked_fleet_and_nothing_else(rclpy_context, python_exe, ros_env, scenario_file,
                                                               tmp_path):
    driver = Driver(rclpy_context)
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, parked_realtime=True)
    try:
        # Zero commands (parked): one step per realtime tick, T of wall time apart (lockstep alone takes them at once)
        driver.command = (0.0, 0.0)
        spin_until(ex, lambda: driver.last_stamp() >= 1.2 - 1e-9, 30, "twelve parked steps")
        walls = np.array([wall for _, wall, _, _ in driver.odom])
        assert np.median(np.diff(walls)) >= 0.8 * T, np.diff(walls)
        np.testing.assert_allclose(driver.odom[-1][2], [2.0, 3.0, 0.5], atol=1e-12)
        # Moving: lockstep as always; the robot drives (0.2 m/s for 1 s of simulated time)
        driver.command = (0.2, 0.2)
        t0, x0 = driver.last_stamp(), driver.odom[-1][2][0]
        spin_until(ex, lambda: driver.last_stamp() >= t0 + 1.0, 30, "ten moving steps")
        assert driver.odom[-1][2][0] > x0 + 0.1
    finally:
        code = sim.stop()
    assert code == 0, sim.output()


def test_watchdog_stops_robot_and_restarts_on_commands(rclpy_context, python_exe, ros_env, scenario_file, tmp_path):
    driver = Driver(rclpy_context)
    driver.command = (0.5, 0.5)
    driver.answer_until = 1.0  # answer steps 0..9, then fall silent
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, command_deadline=0.2, watchdog_timeout=0.3,
                    status_every=1)
    try:
        spin_until(ex, lambda: driver.status and list(driver.status[-1].watchdog_stopped) == [True], 30,
                   "the watchdog to stop the robot")
        stopped_at = driver.odom[-1][2].copy()
        stopped_stamp = driver.last_stamp()
        spin_until(ex, lambda: driver.last_stamp() >= stopped_stamp + 0.5, 30, "steps while stopped")
        np.testing.assert_allclose(driver.odom[-1][2], stopped_at, atol=1e-12)
        assert driver.odom[-1][3] == 0.0
        # Commands resume: the watchdog releases the robot and it drives on.
        driver.answer_until = math.inf
        spin_until(ex, lambda: list(driver.status[-1].watchdog_stopped) == [False] and driver.odom[-1][2][0]
                   > stopped_at[0] + 0.1, 30, "the robot to restart")
    finally:
        code = sim.stop()
    assert code == 0
    out = sim.output()
    assert "watchdog stopped the robot" in out and "commands resumed" in out


def test_non_finite_and_foreign_commands_are_rejected(rclpy_context, python_exe, ros_env, scenario_file, tmp_path):
    driver = Driver(rclpy_context)
    driver.command = (float("nan"), 0.3)
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, status_every=1)
    try:
        spin_until(ex, lambda: driver.status and driver.status[-1].rejected_commands[0] >= 3, 30, "rejections")
        np.testing.assert_allclose(driver.odom[-1][2], [2.0, 3.0, 0.5], atol=1e-12)
        driver.command = (0.3, 0.3)
        driver.frame_id = "other/base_link"
        n = driver.status[-1].rejected_commands[0]
        spin_until(ex, lambda: driver.status[-1].rejected_commands[0] >= n + 3, 30, "foreign-frame rejections")
        np.testing.assert_allclose(driver.odom[-1][2], [2.0, 3.0, 0.5], atol=1e-12)
        assert sim.alive()
    finally:
        code = sim.stop()
    assert code == 0
    out = sim.output()
    assert "non-finite wheel speeds" in out and "command of another robot" in out


def test_autostart_false_waits_for_start_service(rclpy_context, python_exe, ros_env, scenario_file, tmp_path):
    from std_srvs.srv import Trigger

    driver = Driver(rclpy_context)
    driver.command = (0.2, 0.2)
    client = driver.create_client(Trigger, topics.SIM_START_SERVICE)
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, autostart=False)
    try:
        spin_until(ex, lambda: len(driver.clock) >= 10, 30, "idle /clock before the start")
        # Before the start only /clock (at 0 s) goes out: no odometry that a controller could answer.
        assert set(driver.clock) == {0.0} and not driver.odom
        assert client.wait_for_service(timeout_sec=10)
        future = client.call_async(Trigger.Request())
        spin_until(ex, future.done, 10, "the start service")
        assert future.result().success
        spin_until(ex, lambda: driver.last_stamp() >= 1.0, 30, "simulated time after the start")
    finally:
        code = sim.stop()
    assert code == 0


def test_a_controller_that_matches_after_the_start_gets_the_step_it_is_waited_for(rclpy_context, python_exe, ros_env,
                                                                                   scenario_file, tmp_path):
    """Simulated time started (autostart) with the robot's command publisher on the graph but its odometry reader not
    yet matched: the step's odometry went out at once and again after 0.1 s only, so the lockstep waited for the
    controller up to ``lockstep_wait_limit`` (30 s in the launcher) for a step it never received. Past the deadline
    the step is sent again once a second while the controller is waited for: it answers step 0 and time goes on."""
    from rclpy.executors import SingleThreadedExecutor

    early = Node("early_wheel_cmd", context=rclpy_context)
    early.create_publisher(WheelVelocities, "/rover/wheel_cmd", topics.STREAM)  # the controller is on the graph
    ex0 = SingleThreadedExecutor(context=rclpy_context)
    ex0.add_node(early)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, lockstep_wait_limit=120.0)
    try:
        spin_until(ex0, lambda: "waiting" in sim.output(), 60, "the lockstep waiting for the controller")
        driver = Driver(rclpy_context)  # its odometry reader matches only now, steps after the start
        driver.command = (0.2, 0.2)
        ex = make_executor(rclpy_context, driver)
        spin_until(ex, lambda: driver.odom, 60, "the waited-for step's odometry")
        assert driver.odom[0][0] == 0.0, driver.odom[0]  # step 0, the one it is waited for
        spin_until(ex, lambda: driver.last_stamp() >= 1.0, 60, "simulated time going on")
    finally:
        code = sim.stop()
        early.destroy_node()
    assert code == 0


def test_invalid_scenario_exits_2_with_message(python_exe, ros_env, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nworkspace: {xmin: 0, ymin: 0, xmax: -1, ymax: 5}\nrobots: []\n")
    sim = NodeProcess(python_exe, "mrnav_sim.sim.sim_node", params(scenario=bad), ros_env, tmp_path / "bad.log")
    sim.proc.wait(timeout=30)
    assert sim.stop() == 2
    out = sim.output()
    assert "non-positive size" in out and "robots: must be a non-empty list" in out


def test_a_quaternion_of_any_norm_gives_the_yaw_tf2_reads():
    from geometry_msgs.msg import Quaternion

    from mrnav_sim.ros.ros_conversions import yaw_quaternion

    assert math.isclose(quaternion_yaw(Quaternion(x=0.0, y=0.0, z=1.0, w=1.0)), math.pi / 2)  # not normalised
    assert math.isclose(quaternion_yaw(Quaternion(x=0.0, y=0.0, z=-3.0, w=3.0 * math.sqrt(3.0))), -math.pi / 3)
    for yaw in (-3.0, -0.4, 0.0, 1.2, 3.1):
        assert math.isclose(quaternion_yaw(yaw_quaternion(yaw)), yaw, abs_tol=1e-12)
