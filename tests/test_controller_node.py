"""controller_node in-process with a private rclpy context: lockstep answers, stop at the goal, malformed inputs."""
from __future__ import annotations

import math

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from mrnav_msgs.msg import ControllerStatus, TrackingError, WheelVelocities  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from mrnav_sim.ros import topics  # noqa: E402
from mrnav_sim.model.kinematics import RobotParams, body_velocity, step  # noqa: E402
from mrnav_controller.controller_node import ControllerNode  # noqa: E402
from conftest import CONFIG  # noqa: E402

P = RobotParams()
T = 0.1


def stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def make_path(stamps, xy, frame="map") -> Path:
    msg = Path()
    msg.header.frame_id = frame
    for t, (x, y) in zip(stamps, xy):
        ps = PoseStamped()
        ps.header.frame_id = frame
        ps.header.stamp = stamp(t)
        ps.pose.position.x = float(x)
        ps.pose.position.y = float(y)
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


def make_odom(t: float, pose, speeds=(0.0, 0.0)) -> Odometry:
    msg = Odometry()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = "map"
    msg.child_frame_id = "robot1/base_link"
    msg.pose.pose.position.x = float(pose[0])
    msg.pose.pose.position.y = float(pose[1])
    msg.pose.pose.orientation.z = math.sin(0.5 * pose[2])
    msg.pose.pose.orientation.w = math.cos(0.5 * pose[2])
    v, w = body_velocity(np.asarray(speeds, dtype=float), P)
    msg.twist.twist.linear.x = float(v)
    msg.twist.twist.angular.z = float(w)
    return msg


class Harness:
    """The controller node plus a test node that plays the simulator in lockstep."""

    def __init__(self, ctx, **params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.ctrl = ControllerNode(context=ctx, namespace="/robot1", parameter_overrides=overrides)
        self.node = rclpy.create_node("sim_stub", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.ctrl)
        self.ex.add_node(self.node)
        self.plan_pub = self.node.create_publisher(Path, "/robot1/plan", topics.LATCHED)
        self.odom_pub = self.node.create_publisher(Odometry, "/robot1/odom", topics.STREAM)
        self.cmds: list[WheelVelocities] = []
        self.errors: list[TrackingError] = []
        self.status: list[ControllerStatus] = []
        self.logs: list[str] = []
        self.node.create_subscription(WheelVelocities, "/robot1/wheel_cmd", self.cmds.append, topics.STREAM)
        self.node.create_subscription(TrackingError, "/robot1/tracking_error", self.errors.append, topics.STREAM)
        self.node.create_subscription(ControllerStatus, "/robot1/controller_status", self.status.append,
                                      topics.LATCHED)
        self.node.create_subscription(Log, "/rosout", lambda m: self.logs.append(m.msg), 50)

    def spin_until(self, cond, max_spins=400):
        for _ in range(max_spins):
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.05)
        return cond()

    def wait_connected(self):
        assert self.spin_until(lambda: self.odom_pub.get_subscription_count() > 0
                               and self.ctrl.cmd_pub.get_subscription_count() > 0
                               and self.plan_pub.get_subscription_count() > 0)

    def send_plan(self, msg):
        before = len(self.logs)
        self.plan_pub.publish(msg)
        # The plan is taken when the controller logs about it.
        assert self.spin_until(lambda: len(self.logs) > before)

    def answer(self, t, pose, speeds=(0.0, 0.0)) -> WheelVelocities:
        n = len(self.cmds)
        self.odom_pub.publish(make_odom(t, pose, speeds))
        assert self.spin_until(lambda: len(self.cmds) > n), f"no command for the odometry at {t:.1f} s"
        return self.cmds[-1]

    def close(self):
        self.ex.shutdown()
        self.ctrl.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def harness(rclpy_context):
    made = []

    def factory(**params):
        h = Harness(rclpy_context, **params)
        made.append(h)
        h.wait_connected()
        return h

    yield factory
    for h in made:
        h.close()


def test_lockstep_commands_answer_each_sample_and_stop_at_the_goal(harness):
    h = harness(goal_tolerance=0.02)
    n = 31
    stamps = 0.5 + T * np.arange(n)                      # starts at 0.5 s, 0.1 m/s for 3 s
    h.send_plan(make_path(stamps, np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    pose, speeds = np.zeros(3), np.zeros(2)
    answered = []
    for k in range(60):
        t = k * T
        cmd = h.answer(t, pose, speeds)
        answered.append((cmd.header.stamp.sec, cmd.header.stamp.nanosec, cmd.header.frame_id))
        assert (cmd.header.stamp.sec, cmd.header.stamp.nanosec) == (stamp(t).sec, stamp(t).nanosec)
        if t < 0.5 - 1e-9:
            assert cmd.left == 0.0 and cmd.right == 0.0  # HOLDING before the plan's first stamp
        speeds = np.array([cmd.left, cmd.right])
        pose = step(pose, speeds, T, P)
    assert len(answered) == 60 and all(a[2] == "robot1/base_link" for a in answered)
    assert h.cmds[-1].left == 0.0 and h.cmds[-1].right == 0.0
    assert abs(pose[0] - 0.3) <= 0.02 and abs(pose[1]) < 0.005
    assert h.spin_until(lambda: h.status and h.status[-1].state == ControllerStatus.GOAL_REACHED)
    seen = [s.state for s in h.status]
    for state in (ControllerStatus.HOLDING, ControllerStatus.TRACKING, ControllerStatus.GOAL_REACHED):
        assert state in seen
    assert h.errors and abs(h.errors[-1].x_ref - 0.3) < 1e-9


def test_a_fresh_controller_does_not_drive_on_a_plan_that_has_left_its_robot(harness):
    # A replacement controller is given its predecessor's latched plan: a straight 0.2 m/s reference from (0, 0),
    # whose robot stopped at (1.0, 0.0) when its controller died; at t = 20 s its reference is 1 m past the robot.
    # The new one commands zero and waits for a plan (it would otherwise retime onto the old path and drive on),
    # then tracks the plan sent from where the robot stands.
    h = harness()
    n = 101
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.02 * np.arange(n), np.zeros(n)])))
    robot = np.array([1.0, 0.0, 0.0])
    for k in range(5):
        cmd = h.answer(20.0 + k * T, robot)
        assert cmd.left == 0.0 and cmd.right == 0.0
    assert h.spin_until(lambda: h.status and h.status[-1].state == ControllerStatus.WAITING_FOR_PLAN)
    assert "from where the robot stands" in h.status[-1].message
    # the plan from here: 0.1 m/s along +x from (1.0, 0.0) from t = 20.5 s
    h.send_plan(make_path(20.5 + T * np.arange(31), np.column_stack([1.0 + 0.01 * np.arange(31), np.zeros(31)])))
    pose, speeds = robot.copy(), np.zeros(2)
    for k in range(5, 40):
        cmd = h.answer(20.0 + k * T, pose, speeds)
        speeds = np.array([cmd.left, cmd.right])
        pose = step(pose, speeds, T, P)
    assert pose[0] > 1.2 and abs(pose[1]) < 0.005  # it drives on the new plan
    seen = [s.state for s in h.status]
    assert ControllerStatus.TRACKING in seen[seen.index(ControllerStatus.WAITING_FOR_PLAN):]


def test_a_robot_at_its_plans_start_drives_at_once_even_when_the_plan_is_late(harness):
    # the guard above lets every plan that starts at the robot through (5 cm off here), also one that is late
    # against the simulated time (made from the robot's pose while the simulation ran on: it catches up)
    h = harness()
    n = 31
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    cmd = h.answer(0.1, np.array([0.0, 0.05, 0.0]))
    assert cmd.left != 0.0 or cmd.right != 0.0
    h2 = harness()
    h2.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    cmd = h2.answer(2.0, np.array([0.0, 0.0, 0.0]))  # 0.2 m behind its reference, within reach of the path
    assert cmd.left != 0.0 or cmd.right != 0.0


# (controller, largest error after 5 s it must stay under, or None: must stay above 5 cm). The MERNN's bound
# depends on the shipped model (measured 0.12 cm); Kanayama converges more slowly (measured 1.4 cm).
@pytest.mark.parametrize("controller, bound", [("mernn", 0.005), ("kanayama", 0.03), ("feedforward", None)])
def test_only_a_feedback_controller_recovers_from_a_start_offset(harness, controller, bound):
    # The robot starts 5 cm left of a straight 0.1 m/s reference, turned 0.15 rad off it. Feedforward alone
    # keeps both errors (the heading error grows the lateral one by ~1.5 cm per second); feedback removes them.
    h = harness(controller=controller)
    n = 101
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    pose, speeds = np.array([0.0, 0.05, 0.15]), np.zeros(2)
    late = []
    for k in range(n):
        cmd = h.answer(k * T, pose, speeds)
        if k * T >= 5.0:
            late.append(math.hypot(pose[0] - 0.01 * k, pose[1]))
        speeds = np.array([cmd.left, cmd.right])
        pose = step(pose, speeds, T, P)
    if bound is not None:
        assert max(late) < bound, f"{controller}: {max(late):.4f} m off after 5 s"
        assert late[-1] < late[0]  # still converging
    else:
        assert min(late) > 0.05, f"{controller}: {min(late):.4f} m off after 5 s"


@pytest.mark.parametrize("kind, reason", [
    ("empty", "empty"), ("nan", "NaN"), ("frame", "frame"), ("stamps", "increase"),
])
def test_malformed_plan_logs_the_reason_and_commands_zero(harness, kind, reason):
    h = harness()
    n = 5
    stamps = T * np.arange(n)
    xy = np.column_stack([0.01 * np.arange(n), np.zeros(n)])
    if kind == "empty":
        msg = make_path([], [])
    elif kind == "nan":
        xy[2, 1] = np.nan
        msg = make_path(stamps, xy)
    elif kind == "frame":
        msg = make_path(stamps, xy, frame="odom")
    else:
        stamps[3] = stamps[2]
        msg = make_path(stamps, xy)
    h.send_plan(msg)
    cmd = h.answer(0.2, np.zeros(3))
    assert cmd.left == 0.0 and cmd.right == 0.0
    assert h.spin_until(lambda: any(reason in m and "plan rejected" in m for m in h.logs))
    assert h.spin_until(lambda: h.status and h.status[-1].state == ControllerStatus.FAULT)
    assert reason in h.status[-1].message


def test_nan_odometry_logs_and_commands_zero(harness):
    h = harness()
    n = 31
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    assert h.answer(0.0, np.zeros(3)).left > 0.0
    cmd = h.answer(0.1, np.array([np.nan, 0.0, 0.0]))
    assert cmd.left == 0.0 and cmd.right == 0.0
    assert h.spin_until(lambda: any("NaN" in m for m in h.logs))
    assert h.spin_until(lambda: h.status[-1].state == ControllerStatus.FAULT and "NaN" in h.status[-1].message)


def test_odometry_in_other_frames_is_said_once_and_still_tracked(harness):
    """An odometry source of one's own in its own frames (``odom``, ``base_link``) was taken without a word."""
    h = harness()
    n = 31
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    for k in range(3):
        msg = make_odom(k * T, np.array([0.01 * k, 0.0, 0.0]))
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        before = len(h.cmds)
        h.odom_pub.publish(msg)
        assert h.spin_until(lambda: len(h.cmds) > before)
        assert h.cmds[-1].left > 0.0  # still tracked
    said = "odometry in frame 'odom' for 'base_link': expected 'map' for 'robot1/base_link'"
    assert h.spin_until(lambda: any(said in m for m in h.logs))
    h.spin_until(lambda: False, max_spins=10)
    assert sum(said in m for m in h.logs) == 1


def test_odometry_with_no_rotation_or_stamped_out_of_order_is_said_once_and_still_tracked(harness):
    """An orientation of all zeros (not a rotation: heading read as 0) and a stamp older than the newest were taken
    without a word (an integrator's odometry source of its own)."""
    h = harness()
    n = 31
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    for k in (0, 1, 2, 4, 3, 5):  # sample 3 comes after sample 4
        msg = make_odom(k * T, np.array([0.01 * k, 0.0, 0.0]))
        if k >= 1:
            msg.pose.pose.orientation.z = msg.pose.pose.orientation.w = 0.0
        before = len(h.cmds)
        h.odom_pub.publish(msg)
        assert h.spin_until(lambda: len(h.cmds) > before)
        assert math.isfinite(h.cmds[-1].left) and math.isfinite(h.cmds[-1].right)  # still tracked
    zero = "odometry orientation (x, y, z, w) = (0, 0, 0, 0) is not a rotation"
    back = "odometry stamped 0.300 s after one stamped 0.400 s: out of order"
    assert h.spin_until(lambda: any(zero in m for m in h.logs) and any(back in m for m in h.logs)), h.logs
    h.spin_until(lambda: False, max_spins=10)
    assert sum(zero in m for m in h.logs) == 1 and sum(back in m for m in h.logs) == 1


def test_a_model_that_fails_to_load_is_a_fault_with_zero_command(harness, tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text("{ not json", encoding="utf-8")
    h = harness(model_file=str(bad))
    n = 31
    h.send_plan(make_path(T * np.arange(n), np.column_stack([0.01 * np.arange(n), np.zeros(n)])))
    cmd = h.answer(0.5, np.zeros(3))
    assert cmd.left == 0.0 and cmd.right == 0.0
    assert h.spin_until(lambda: any("corrupt JSON" in m for m in h.logs))
    assert h.spin_until(lambda: h.status and h.status[-1].state == ControllerStatus.FAULT
                        and "corrupt JSON" in h.status[-1].message)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_node_process_exits_0_on_signal_without_traceback(rclpy_context, ros_env, python_exe, sig):
    import signal
    import subprocess
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([python_exe, "-m", "mrnav_controller.controller_node", "--ros-args", "-r",
                             "__ns:=/robot1", "--params-file", str(repo / "config" / "controller.yaml"),
                             "-p", f"scenario:={repo / 'config' / 'paper_three_robots.yaml'}"],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        node = rclpy.create_node("watcher", context=rclpy_context)
        got: list[ControllerStatus] = []
        node.create_subscription(ControllerStatus, "/robot1/controller_status", got.append, topics.LATCHED)
        ex = SingleThreadedExecutor(context=rclpy_context)
        ex.add_node(node)
        for _ in range(600):                       # wait on the topic, not on a fixed sleep
            if got or proc.poll() is not None:
                break
            ex.spin_once(timeout_sec=0.05)
        assert got and got[-1].state == ControllerStatus.WAITING_FOR_PLAN, proc.poll()
        proc.send_signal(getattr(signal, sig))
        proc.send_signal(getattr(signal, sig))  # again (Ctrl-C reaches the group, and ros2 launch sends SIGINT too):
        out, err = proc.communicate(timeout=30)  # still a clean exit, not death by the signal on the way out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def test_a_model_trained_for_another_sample_time_faults_with_the_way_out(harness, tmp_path):
    # the shipped model (T = 0.1 s) on a scenario sampled every 0.05 s: the FAULT says how to go on
    import yaml

    doc = yaml.safe_load((CONFIG / "swap_two_robots.yaml").read_text())
    doc["sample_time"] = 0.05
    scenario = tmp_path / "fast.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    h = harness(scenario=str(scenario))
    assert h.spin_until(lambda: h.status and h.status[-1].state == ControllerStatus.FAULT)
    message = h.status[-1].message
    assert "trained for sample_time = 0.1 but the robot has 0.05" in message, message
    assert "python -m mrnav_controller.train" in message and "--controller kanayama" in message, message


def test_parameters_are_read_only_after_the_start(harness):
    # read once into the config: a set at run time (ros2 param set) is refused, not answered "successful"
    h = harness()
    result = h.ctrl.set_parameters([Parameter("status_period", value=2.0)])[0]
    assert not result.successful and "read-only" in result.reason, result
    assert h.ctrl.get_parameter("status_period").value != 2.0


def test_cmd_vel_carries_each_wheel_command_as_body_velocities(harness):
    from geometry_msgs.msg import Twist

    h = harness()
    twists: list[Twist] = []
    h.node.create_subscription(Twist, "/robot1/cmd_vel", twists.append, topics.STREAM)
    assert h.spin_until(lambda: h.ctrl.twist_pub.get_subscription_count() > 0)
    n = 41  # a quarter circle of 1 m radius in 4 s: both wheels turning, at different speeds
    stamps = T * np.arange(n)
    a = 0.5 * math.pi * np.arange(n) / (n - 1)
    h.send_plan(make_path(stamps, np.column_stack([np.sin(a), 1.0 - np.cos(a)])))
    pose, speeds = np.zeros(3), np.zeros(2)
    for k in range(30):
        cmd = h.answer(k * T, pose, speeds)
        speeds = np.array([cmd.left, cmd.right])
        pose = step(pose, speeds, T, P)
    assert h.spin_until(lambda: len(twists) >= 20)  # (the subscriber count is cached for a moment at the start)
    body = [tuple(float(x) for x in body_velocity(np.array([c.left, c.right]), P)) for c in h.cmds]
    got = [(t.linear.x, t.angular.z) for t in twists]
    # the twists are the commands of one run of steps, in order, each right after its wheel command
    starts = [j for j in range(len(body) - len(got) + 1)
              if all(g == pytest.approx(b, abs=1e-12) for g, b in zip(got, body[j:j + len(got)]))]
    assert starts, (got[:3], body[:3])
    assert all(t.linear.y == t.linear.z == t.angular.x == t.angular.y == 0.0 for t in twists)
    moving = sum(abs(c.right - c.left) > 1e-3 for c in h.cmds[starts[0]:starts[0] + len(got)])
    assert moving >= 10
