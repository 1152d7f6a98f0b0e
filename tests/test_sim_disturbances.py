"""sim_node with disturbances, as a real process: odometry drifts, /<robot>/ground_truth keeps the true pose."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage

from mrnav_sim.ros import topics
from mrnav_sim.ros.ros_conversions import quaternion_yaw, time_seconds
from rosutil import make_executor, spin_until
from test_sim_node import T, Driver, start_sim


@pytest.fixture
def drifting_scenario(tmp_path):
    doc = {"name": "one-robot", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 10.0},
           "sample_time": T, "robots": [{"name": "rover", "start": [2.0, 3.0, 0.5], "goal": [8.0, 8.0]}],
           "disturbances": {"seed": 3, "odom_drift": {"position_m_per_sqrt_s": 0.05, "yaw_rad_per_sqrt_s": 0.02}}}
    path = tmp_path / "drift.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_odometry_drifts_while_ground_truth_and_step_records_keep_the_true_pose(
        rclpy_context, python_exe, ros_env, drifting_scenario, tmp_path):
    driver = Driver(rclpy_context)
    truth: dict[int, np.ndarray] = {}

    def on_truth(msg: Odometry) -> None:
        p = msg.pose.pose
        assert msg.header.frame_id == "map" and msg.child_frame_id == "rover/base_link"
        truth[round(time_seconds(msg.header.stamp) / T)] = np.array([p.position.x, p.position.y,
                                                                     quaternion_yaw(p.orientation)])

    driver.create_subscription(Odometry, f"/rover/{topics.GROUND_TRUTH}", on_truth, topics.STREAM)
    covariance: dict[int, np.ndarray] = {}  # the odometry's pose covariance (6 x 6) by step
    truth_covariance = []

    twist_covariance = []

    def on_odom(msg: Odometry) -> None:
        covariance[round(time_seconds(msg.header.stamp) / T)] = np.array(msg.pose.covariance).reshape(6, 6)
        twist_covariance.append(np.any(np.array(msg.twist.covariance)))

    driver.create_subscription(Odometry, f"/rover/{topics.ODOM}", on_odom, topics.STREAM)
    tf_poses: dict[int, np.ndarray] = {}  # /tf's map -> rover/base_link by step

    def on_tf(msg: TFMessage) -> None:
        assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [("map", "rover/base_link")]
        t = msg.transforms[0]
        tf_poses[round(time_seconds(t.header.stamp) / T)] = np.array(
            [t.transform.translation.x, t.transform.translation.y, quaternion_yaw(t.transform.rotation)])

    driver.create_subscription(TFMessage, topics.TF, on_tf, topics.TF_QOS)
    driver.create_subscription(Odometry, f"/rover/{topics.GROUND_TRUTH}",
                               lambda msg: truth_covariance.append(np.any(np.array(msg.pose.covariance))),
                               topics.STREAM)
    driver.command = (0.3, 0.3)
    ex = make_executor(rclpy_context, driver)
    # The scenario sets the drift; a node parameter adds a slip bias (left wheel 2 % fast, right 2 % slow).
    sim = start_sim(python_exe, ros_env, drifting_scenario, tmp_path, driver, ex, max_sim_time=5.0,
                    **{"disturbances.wheel_slip_bias": "[0.02, -0.02]"})
    try:
        spin_until(ex, lambda: driver.last_stamp() >= 5.0 - 1e-9 and max(truth, default=0) >= 50, 60,
                   "5 s of odometry and ground truth")
    finally:
        code = sim.stop()
    assert code == 0, sim.output()
    odom = {round(s / T): pose for s, _, pose, _ in driver.odom}
    common = sorted(set(odom) & set(truth) - {0})
    assert len(common) >= 40
    # Ground truth: the slipping robot turns right at (0.294 - 0.306) / 0.2 = -0.06 rad/s, closed form.
    for k in common:
        assert math.remainder(truth[k][2] - (0.5 - 0.06 * k * T), 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    drift = np.array([np.hypot(*(odom[k][:2] - truth[k][:2])) for k in common])
    assert np.max(drift) > 0.01  # 0.05 m/sqrt(s) over 5 s: centimetres
    assert np.all(np.diff(drift[:5]) != 0)  # a random walk, not a constant offset
    # The odometry says how far it may be off: the random walk's variance, 0.05^2 m^2/s and 0.02^2 rad^2/s, times
    # the time since the start (no fix here); the ground truth's covariance is 0.
    stepped = sorted(k for k in covariance if k > 0)
    assert len(stepped) >= 40 and truth_covariance and not any(truth_covariance)
    for k in stepped:
        expected = np.zeros((6, 6))
        expected[0, 0] = expected[1, 1] = 0.05 ** 2 * k * T
        expected[5, 5] = 0.02 ** 2 * k * T
        np.testing.assert_allclose(covariance[k], expected, rtol=1e-9, atol=1e-15)
    assert twist_covariance and not any(twist_covariance)  # no wheel noise: the encoders' twist is the motion
    # /tf places the robot where its odometry says (the estimate a localisation would give), not at the truth.
    on_both = sorted(set(tf_poses) & set(odom) & set(truth) - {0})
    assert len(on_both) >= 40
    for k in on_both:
        np.testing.assert_allclose(tf_poses[k], odom[k], atol=1e-12)
    assert max(np.hypot(*(tf_poses[k][:2] - truth[k][:2])) for k in on_both) > 0.01
    # The step records carry both: true pose (collisions, metrics) and what the odometry reported.
    recs = {rec.step: rec for rec in driver.steps}
    checked = [k for k in common if k in recs]
    assert len(checked) >= 40
    for k in checked:
        rec = recs[k]
        np.testing.assert_allclose([rec.x[0], rec.y[0], rec.yaw[0]], truth[k], atol=1e-12)
        np.testing.assert_allclose([rec.odom_x[0], rec.odom_y[0], rec.odom_yaw[0]], odom[k], atol=1e-12)


def test_a_misspelled_disturbance_parameter_is_refused_with_the_names_that_exist(rclpy_context):
    """``-p disturbances.wheel_noize:=0.05`` (a typo) used to start the simulator with no disturbance and no word;
    it is refused like an invalid value, naming the parameter and listing the real ones. A correct override
    passes."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from mrnav_sim.sim.disturbance_params import declare_disturbances
    from mrnav_sim.sim.disturbances import NONE

    typo = Node("sim_typo", context=rclpy_context,
                parameter_overrides=[Parameter("disturbances.wheel_noize", value=0.05)])
    try:
        with pytest.raises(ValueError, match=r"disturbances\.wheel_noize: no such parameter") as err:
            declare_disturbances(typo, NONE)
        assert "disturbances.wheel_noise" in str(err.value)
    finally:
        typo.destroy_node()
    good = Node("sim_good", context=rclpy_context,
                parameter_overrides=[Parameter("disturbances.wheel_noise", value=0.05)])
    try:
        assert declare_disturbances(good, NONE).wheel_noise == 0.05
    finally:
        good.destroy_node()


JAZZY_TF_MESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
"""The type hash of ROS 2 Jazzy's tf2_msgs/msg/TFMessage (``ros2 topic info -v /tf`` of a Jazzy node): RViz and
tf2 listeners of a ROS 2 installation match /tf by it."""


def test_tf_message_is_the_type_tf2_listeners_of_jazzy_read(rclpy_context):
    """tf2_msgs is not on PyPI: make setup builds its TFMessage from interfaces/tf2_msgs. Its fields must give
    Jazzy's own type hash, or a ROS 2 installation's RViz and tf2 would not read mrnav's /tf."""
    from rclpy.node import Node

    node = Node("tf_type_check", context=rclpy_context)
    try:
        node.create_publisher(TFMessage, topics.TF, topics.TF_QOS)
        (info,) = node.get_publishers_info_by_topic(topics.TF)
        assert info.topic_type == "tf2_msgs/msg/TFMessage"
        assert str(info.topic_type_hash) == JAZZY_TF_MESSAGE_HASH
    finally:
        node.destroy_node()


def test_odometry_twist_covariance_is_the_wheel_noises(rclpy_context, python_exe, ros_env, tmp_path):
    """With wheel noise the encoders' twist (what /odom reports) is off the ground's motion by sigma w per wheel:
    ``twist.covariance`` carries that variance, sigma^2 (w_l^2 + w_r^2) / 4 and / b^2, the rest 0."""
    from mrnav_sim.model.scenario import load_scenario

    sigma = 0.05
    doc = {"name": "one-robot", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 10.0},
           "sample_time": T, "robots": [{"name": "rover", "start": [2.0, 3.0, 0.5], "goal": [8.0, 8.0]}],
           "disturbances": {"seed": 4, "wheel_noise": sigma}}
    path = tmp_path / "noisy.yaml"
    path.write_text(yaml.safe_dump(doc))
    base = load_scenario(path).robot.wheel_base
    driver = Driver(rclpy_context)
    twist: dict[int, np.ndarray] = {}
    driver.create_subscription(Odometry, f"/rover/{topics.ODOM}", lambda msg: twist.__setitem__(
        round(time_seconds(msg.header.stamp) / T), np.array(msg.twist.covariance).reshape(6, 6)), topics.STREAM)
    driver.command = (0.2, 0.4)
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, path, tmp_path, driver, ex, max_sim_time=1.0)
    try:
        spin_until(ex, lambda: driver.last_stamp() >= 1.0 - 1e-9 and max(twist, default=0) >= 10, 60,
                   "1 s of odometry")
    finally:
        code = sim.stop()
    assert code == 0, sim.output()
    expected = np.zeros((6, 6))
    expected[0, 0] = sigma ** 2 * (0.2 ** 2 + 0.4 ** 2) / 4
    expected[5, 5] = sigma ** 2 * (0.2 ** 2 + 0.4 ** 2) / base ** 2
    driven = [k for k in twist if k >= 3]  # the command of step k - 1 is on the wheels (no lag configured)
    assert len(driven) >= 5
    for k in driven:
        np.testing.assert_allclose(twist[k], expected, rtol=1e-9, atol=1e-15)
