"""The end-of-run drain of the bag recorder: which controllers' answers are still on their way (no ROS graph)."""
from __future__ import annotations

from types import SimpleNamespace

from mrnav_sim.record.bag_recorder import BagRecorder


def _recorder(counts: dict) -> BagRecorder:
    return BagRecorder(node=None, writer=SimpleNamespace(counts=dict(counts)))


def test_answers_behind_their_odometry_are_named_and_a_failed_controller_is_left_out():
    counts = {"/robot1/odom": 463, "/robot1/wheel_cmd": 463, "/robot1/tracking_error": 463,
              "/robot2/odom": 463, "/robot2/wheel_cmd": 462, "/robot2/tracking_error": 463,
              "/robot3/odom": 40, "/robot3/wheel_cmd": 30, "/robot3/tracking_error": 30,
              "/mrnav/fleet_step": 463, "/clock": 463}
    rec = _recorder(counts)
    assert rec.unanswered() == ["/robot2/wheel_cmd", "/robot3/wheel_cmd", "/robot3/tracking_error"]
    assert rec.unanswered(skip=["robot3"]) == ["/robot2/wheel_cmd"]
    rec.writer.counts["/robot2/wheel_cmd"] += 1  # the last command arrives
    assert rec.unanswered(skip={"robot3": "controller crashed"}) == []


def test_topics_not_recorded_are_not_waited_for():
    rec = _recorder({"/robot1/odom": 10, "/robot1/wheel_cmd": 10})  # tracking errors not recorded (none seen)
    assert rec.unanswered() == []
    assert _recorder({"/odom": 5, "/wheel_cmd": 0}).unanswered() == []  # not a robot's namespace


def test_the_simulators_idle_republishing_does_not_keep_the_drain_waiting():
    written = []
    writer = SimpleNamespace(counts={}, closed=False, write=lambda topic, stamp, data: written.append(topic))
    rec = BagRecorder(node=None, writer=writer)
    rec.last_message = 0.0
    for topic in ("/clock", "/mrnav/sim_status", "/rosout"):  # every 0.2 s while simulated time is paused
        rec._on_raw(topic, b"\0")
    assert rec.last_message == 0.0 and written == ["/clock", "/mrnav/sim_status", "/rosout"], "recorded, not counted"
    rec._on_raw("/robot1/wheel_cmd", b"\0")
    assert rec.last_message > 0.0


def test_a_repeated_odometry_sample_is_waited_for_on_its_command_only():
    """The simulator re-sends a step whose command is late (same stamp); the controller answers the repeat with its
    last command and no tracking error. The drain must not wait for that tracking error (it waited its whole 3 s and
    the launcher noted 'fewer messages than odometry samples' though nothing was missing)."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from mrnav_sim.ros.batch_codec import OdometryCodec
    from mrnav_sim.ros.ros_conversions import time_msg

    counts: dict = {}

    def count(topic):
        counts[topic] = counts.get(topic, 0) + 1

    writer = SimpleNamespace(counts=counts, closed=False, write=lambda topic, stamp, data: count(topic),
                             write_many=lambda names, stamp, datas: [count(t) for t in names])
    rec = BagRecorder(node=None, writer=writer)
    rec._take_from_batches("/robot1/odom", "odom", 1)  # robot1's odometry from batches, robot2's one by one
    for t in (6.6, 6.7, 6.7):  # the 6.7 s sample twice
        rows = OdometryCodec.Rows()
        rows.add("robot1", OdometryCodec.new_message("robot1"))
        rows.sec[-1], rows.nanosec[-1] = time_msg(t).sec, time_msg(t).nanosec
        rec._on_batch("odom", rows.message())
        msg = Odometry()
        msg.header.stamp = time_msg(t)
        rec._on_lane_raw("/robot2/odom", serialize_message(msg))
    assert rec.repeats == {"/robot1/odom": 1, "/robot2/odom": 1}
    assert counts == {"/robot1/odom": 3, "/robot2/odom": 3}
    counts.update({"/robot1/wheel_cmd": 3, "/robot1/tracking_error": 2,
                   "/robot2/wheel_cmd": 3, "/robot2/tracking_error": 2})
    assert rec.unanswered() == []
    counts.update({"/robot1/wheel_cmd": 2, "/robot2/tracking_error": 1})  # now an answer is really missing
    assert rec.unanswered() == ["/robot1/wheel_cmd", "/robot2/tracking_error"]
