"""The step bridge of a split graph (mrnav_sim.ros.step_bridge, mrnav_sim.ros.batch_codec), without DDS.

The batches must carry the per-robot messages exactly (a controller on the other host must compute what it
computes on one host), and the hand-over must be negotiated robot by robot: a subscription is switched to
batches on its robot's first row and never takes its DDS samples again; a publisher keeps its DDS copy
while anyone but the bridged subscription listens. The whole-graph check is tests/test_two_hosts.py.
"""
from __future__ import annotations

import math

from rclpy.serialization import deserialize_message, serialize_message

from mrnav_msgs.msg import OdometryBatch, TrackingError, WheelVelocities, WheelVelocitiesBatch
from nav_msgs.msg import Odometry

from mrnav_sim.ros import topics
from mrnav_sim.ros.batch_codec import OdometryCodec, TrackingErrorCodec, WheelVelocitiesCodec
from mrnav_sim.ros.ros_conversions import time_msg
from mrnav_sim.ros.step_bridge import BRIDGE_TOPICS, LANE_TOPICS, ROW_HOOK, StepBridge
from mrnav_sim.sim.sim_node import SimNode


def _odometry(robot: str, t: float, pose, v: float, omega: float) -> Odometry:
    msg = OdometryCodec.new_message(robot)
    return SimNode._fill(msg, time_msg(t), list(pose), v, omega)  # exactly as the simulator fills it


def _command(robot: str, t: float, left: float, right: float) -> WheelVelocities:
    msg = WheelVelocities(left=left, right=right)
    msg.header.stamp = time_msg(t)
    msg.header.frame_id = topics.base_frame(robot)
    return msg


def _over_the_wire(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_odometry_batch_carries_each_sample_exactly():
    sent = [_odometry("robot1", 4.3, (1.25, -0.5, 2.9), 0.31, -0.7),
            _odometry("robot2", 4.3, (-3.0, 7.125, -3.1), 0.0, 1.5),
            _odometry("robot3", 4.2, (0.1, 0.2, 1e-9), -0.2, 0.0)]
    rows = OdometryCodec.Rows()
    for msg in sent:
        rows.add(msg.child_frame_id.split("/")[0], msg)
    batch = _over_the_wire(rows.message())
    assert isinstance(batch, OdometryBatch) and list(batch.robot_names) == ["robot1", "robot2", "robot3"]
    assert (batch.header.stamp.sec, batch.header.stamp.nanosec) == (4, 300_000_000)  # the newest row
    for j, (robot, original) in enumerate(zip(batch.robot_names, sent)):
        received = OdometryCodec.fill(OdometryCodec.new_message(robot), batch, j)
        assert received == original  # every field, covariances and frames included
    rows.clear()
    assert len(rows) == 0


def test_odometry_batch_carries_the_pose_variances_and_clears_a_reused_message():
    sent = [_odometry("robot1", 1.0, (1.0, 2.0, 0.5), 0.2, 0.1), _odometry("robot2", 1.0, (3.0, 4.0, -0.5), 0.0, 0.0)]
    for msg, var, twist in zip(sent, ([4e-6, 4e-6, 9e-6], [1e-6, 2e-6, 3e-6]), ([2e-5, 5e-4], [0.0, 0.0])):
        SimNode._fill_covariance(msg, var)
        SimNode._fill_twist_covariance(msg, twist)
    rows = OdometryCodec.Rows()
    for msg in sent:
        rows.add(msg.child_frame_id.split("/")[0], msg)
    batch = _over_the_wire(rows.message())
    assert list(batch.var_yaw) == [9e-6, 3e-6] and list(batch.var_omega) == [5e-4, 0.0]
    assert OdometryCodec.fill(OdometryCodec.new_message("robot1"), batch, 0) == sent[0]  # twist covariance too
    reused = OdometryCodec.new_message("robot2")
    assert OdometryCodec.fill(reused, batch, 1) == sent[1]  # the whole 6 x 6 covariance included
    rows.clear()
    rows.add("robot2", _odometry("robot2", 1.1, (3.0, 4.0, -0.5), 0.0, 0.0))  # exact odometry again
    exact = _over_the_wire(rows.message())
    assert len(exact.var_x) == len(exact.var_v) == 0  # all-zero covariances are not sent (16 bytes a robot less)
    assert all(v == 0.0 for v in OdometryCodec.fill(reused, exact, 0).pose.covariance)
    assert all(v == 0.0 for v in OdometryCodec.fill(OdometryCodec.fill(OdometryCodec.new_message("robot1"), batch, 0),
                                                    exact, 0).twist.covariance)


def test_a_refilled_odometry_gets_a_new_stamp_object():
    # A controller keeps the odometry's stamp in its last command: refilling must not change that command.
    batch = OdometryCodec.Rows()
    batch.add("robot1", _odometry("robot1", 0.1, (0, 0, 0), 0, 0))
    batch.add("robot1", _odometry("robot1", 0.2, (0, 0, 0), 0, 0))
    msg = batch.message()
    target = OdometryCodec.new_message("robot1")
    kept = OdometryCodec.fill(target, msg, 0).header.stamp
    OdometryCodec.fill(target, msg, 1)
    assert (kept.sec, kept.nanosec) == (0, 100_000_000)


def test_wheel_command_batch_carries_each_command_exactly():
    sent = [_command("robot1", 0.1, 0.5, -0.25), _command("robot2", 0.0, math.nan, 1.0)]
    sent[1].header.frame_id = "robot3/base_link"  # another robot's frame: the simulator must still see it
    rows = WheelVelocitiesCodec.Rows()
    for robot, msg in zip(("robot1", "robot2"), sent):
        rows.add(robot, msg)
    batch = _over_the_wire(rows.message())
    assert isinstance(batch, WheelVelocitiesBatch)
    got = [WheelVelocitiesCodec.fill(WheelVelocitiesCodec.new_message(r), batch, j)
           for j, r in enumerate(batch.robot_names)]
    assert got[0] == sent[0]
    assert got[1].header == sent[1].header and got[1].right == 1.0 and math.isnan(got[1].left)


# ------------------------------------------------------------------ negotiation, with stand-ins for rclpy
WIRE: list = []  # (topic, message) in the order they reached "DDS"


class _Pub:
    def __init__(self, topic, msg_type, matched):
        self.topic_name, self.msg_type, self.qos_profile = topic, msg_type, topics.STREAM
        self.matched, self.sent = matched, []

        def publish(msg):
            self.sent.append(msg)
            WIRE.append((topic, msg))
        self.publish = publish

    def get_subscription_count(self):
        return self.matched


class _Sub:
    def __init__(self, topic, msg_type, callback):
        self.topic_name, self.msg_type, self.qos_profile, self.raw = topic, msg_type, topics.STREAM, False
        self.callback = callback


class _Node:
    def __init__(self, peers=1):
        self.publishers, self._subscriptions, self.wakes, self.peers = [], [], 0, peers

    @property
    def subscriptions(self):
        return list(self._subscriptions)

    def _wake_executor(self):
        self.wakes += 1

    def create_publisher(self, msg_type, topic, qos):
        pub = _Pub(topic, msg_type, self.peers)
        self.publishers.append(pub)
        return pub

    def create_subscription(self, msg_type, topic, callback, qos):
        sub = _Sub(topic, msg_type, callback)
        self._subscriptions.append(sub)
        return sub


def _sim_side(matched_odom: int):
    """A stand-in simulator (odom publishers, wheel_cmd subscriptions of robot1 and robot2) and its bridge."""
    sim, got = _Node(), []
    for robot in ("robot1", "robot2"):
        sim.publishers.append(_Pub(f"/{robot}/odom", Odometry, matched_odom))
        sim._subscriptions.append(_Sub(f"/{robot}/wheel_cmd", WheelVelocities, lambda m, r=robot: got.append((r, m))))
    sim.publishers.append(_Pub("/clock", object, 1))
    container = _Node(peers=1)
    bridge = StepBridge.build(container, [("sim", sim)])
    return sim, container, bridge, got


def test_the_simulator_side_batches_odometry_and_takes_commands_robot_by_robot():
    sim, container, bridge, got = _sim_side(matched_odom=1)
    batch_pub = next(p for p in container.publishers if p.topic_name == BRIDGE_TOPICS["odom"])
    cmd_batches = next(s for s in container._subscriptions if s.topic_name == BRIDGE_TOPICS["wheel_cmd"])
    odom1, odom2, clock = sim.publishers
    dds1, dds2 = odom1.sent, odom2.sent  # what reached DDS (publish was replaced by the tap)
    WIRE.clear()
    clock.publish("clock of step 0")
    odom1.publish(_odometry("robot1", 0.0, (1, 2, 0.5), 0, 0))
    odom2.publish(_odometry("robot2", 0.0, (3, 4, 0.5), 0, 0))
    assert WIRE == []  # held until the round ends
    assert bridge.flush() == 1 and bridge.flush() == 0
    # The batch first; then, in their order, what observers get (no peer has answered yet: the per-robot
    # copies still go out).
    assert [t for t, _ in WIRE] == [BRIDGE_TOPICS["odom"], "/clock", "/robot1/odom", "/robot2/odom"]
    assert list(batch_pub.sent[0].robot_names) == ["robot1", "robot2"]

    # The controllers' host answers robot1 in a batch: robot1's subscription switches, robot2's does not.
    cmd_rows = WheelVelocitiesCodec.Rows()
    cmd_rows.add("robot1", _command("robot1", 0.0, 0.4, 0.6))
    sub1, sub2 = sim.subscriptions
    cmd_batches.callback(cmd_rows.message())
    assert got == [("robot1", _command("robot1", 0.0, 0.4, 0.6))]
    assert sub1 not in sim._subscriptions and sub2 in sim._subscriptions and sim.wakes == 1
    sub1.callback(_command("robot1", 0.0, 9.0, 9.0))  # a DDS sample the executor had already queued: dropped
    assert len(got) == 1
    assert bridge.switched == {"odom": [], "wheel_cmd": ["robot1"]}

    odom1.publish(_odometry("robot1", 0.1, (1, 2, 0.5), 0, 0))
    odom2.publish(_odometry("robot2", 0.1, (3, 4, 0.5), 0, 0))
    bridge.flush()
    assert len(dds1) == 1 and len(dds2) == 2  # robot1's only listener takes the batch now; robot2 not yet
    assert list(batch_pub.sent[1].robot_names) == ["robot1", "robot2"]

    bridge.drop("sim")  # the node stops: its subscription goes back to it with its own callback
    assert sub1 in sim._subscriptions
    sub1.callback(_command("robot1", 0.2, 1.0, 1.0))
    assert got[-1][0] == "robot1" and got[-1][1].left == 1.0


def test_a_second_listener_keeps_the_per_robot_copy():
    sim, container, bridge, _ = _sim_side(matched_odom=2)  # the bridged controller and a bag recorder
    rows = WheelVelocitiesCodec.Rows()
    rows.add("robot1", _command("robot1", 0.0, 0.0, 0.0))
    next(s for s in container._subscriptions if s.topic_name == BRIDGE_TOPICS["wheel_cmd"]).callback(rows.message())
    odom1 = sim.publishers[0]
    odom1.publish(_odometry("robot1", 0.1, (0, 0, 0), 0, 0))
    bridge.flush()
    assert len(odom1.sent) == 1


def test_the_controllers_side_takes_odometry_and_batches_commands():
    controllers, got = _Node(), []
    for robot in ("robot1", "robot2"):
        controllers.publishers.append(_Pub(f"/{robot}/wheel_cmd", WheelVelocities, 1))
        controllers._subscriptions.append(_Sub(f"/{robot}/odom", Odometry, lambda m, r=robot: got.append((r, m))))
    container = _Node(peers=1)
    bridge = StepBridge.build(container, [("controllers", controllers)])
    assert [p.topic_name for p in container.publishers] == [BRIDGE_TOPICS["wheel_cmd"]]
    assert [s.topic_name for s in container._subscriptions] == [BRIDGE_TOPICS["odom"]]
    rows = OdometryCodec.Rows()
    rows.add("robot1", _odometry("robot1", 0.5, (1, 1, 1), 0.1, 0.2))
    rows.add("robot2", _odometry("robot2", 0.5, (2, 2, 2), 0.3, 0.4))
    container._subscriptions[0].callback(rows.message())
    assert [r for r, _ in got] == ["robot1", "robot2"] and controllers._subscriptions == []
    assert got[1][1] == _odometry("robot2", 0.5, (2, 2, 2), 0.3, 0.4)
    WIRE.clear()
    controllers.publishers[0].publish(_command("robot1", 0.5, 0.1, 0.1))
    controllers.publishers[1].publish(_command("robot2", 0.5, 0.2, 0.2))
    assert bridge.flush() == 1
    # The simulator's side sent both robots' odometry in batches, so it takes their commands from ours: one
    # message for the step, no per-robot copies.
    assert [t for t, _ in WIRE] == [BRIDGE_TOPICS["wheel_cmd"]]
    assert list(WIRE[0][1].robot_names) == ["robot1", "robot2"]


def test_where_nothing_crosses_the_process_only_recorders_get_batches():
    # One host, everything composed: the simulator's odometry and the controllers' commands stay inside. No
    # feed, no hold: only batches for bag recorders, while one subscribes them.
    node = _Node()
    node.publishers.append(_Pub("/robot1/odom", Odometry, 1))
    node._subscriptions.append(_Sub("/robot1/odom", Odometry, lambda m: None))
    node.publishers.append(_Pub("/robot1/wheel_cmd", WheelVelocities, 1))
    node._subscriptions.append(_Sub("/robot1/wheel_cmd", WheelVelocities, lambda m: None))
    container = _Node(peers=0)
    bridge = StepBridge.build(container, [("graph", node)])
    assert container._subscriptions == [] and len(node._subscriptions) == 2
    assert sorted(p.topic_name for p in container.publishers) == sorted(BRIDGE_TOPICS.values())
    assert bridge.switched == {"odom": [], "wheel_cmd": []}
    WIRE.clear()
    node.publishers[0].publish(_odometry("robot1", 0.1, (0, 0, 0), 0, 0))
    assert [t for t, _ in WIRE] == ["/robot1/odom"]  # at once, as without a bridge
    assert bridge.flush() == 0  # no reader of the batches: no rows kept


def _recorded_graph(readers: int, echo: int):
    """A stand-in composed graph for the recorders' batches: robot1's odometry handed over inside, its
    ground_truth and tracking_error (published while listened to) read by ``echo`` per-robot subscriptions."""
    node = _Node()
    odom = _Pub("/robot1/odom", Odometry, 1)
    truth = _Pub("/robot1/ground_truth", Odometry, echo)
    error = _Pub("/robot1/tracking_error", TrackingError, echo)
    node.publishers += [odom, truth, error, _Pub("/clock", object, 1)]
    node._subscriptions.append(_Sub("/robot1/odom", Odometry, lambda m: None))
    container = _Node(peers=readers)
    bridge = StepBridge.build(container, [("graph", node)], peers=False)
    return node, container, bridge, (odom, truth, error)


def test_recorder_batches_carry_every_lane_and_replace_the_per_robot_copies():
    node, container, bridge, (odom, truth, error) = _recorded_graph(readers=1, echo=0)
    assert sorted(p.topic_name for p in container.publishers) == sorted(
        LANE_TOPICS[t] for t in ("odom", "ground_truth", "tracking_error"))
    assert container._subscriptions == []  # takes nothing from batches
    # The recorder counts as a listener of the lanes published only while listened to.
    assert truth.get_subscription_count() == 1 and error.get_subscription_count() == 1
    WIRE.clear()
    sample = _odometry("robot1", 0.2, (1.5, -2.0, 0.3), 0.2, -0.1)
    err = TrackingError(ex=0.01, ey=-0.02, eyaw=0.003, ex_map=0.1, ey_map=0.2, eyaw_map=0.3, x_ref=1.0, y_ref=2.0,
                        yaw_ref=3.0)
    err.header.stamp, err.header.frame_id = time_msg(0.2), topics.MAP_FRAME
    odom.publish(sample)
    truth.publish(sample)
    error.publish(err)
    node.publishers[3].publish("clock")
    # The hand-off still gets the odometry; ground_truth and tracking_error have no per-robot reader: no DDS.
    assert [t for t, _ in WIRE] == ["/robot1/odom", "/clock"]
    assert bridge.flush() == 3
    batches = {t: m for t, m in WIRE[2:]}
    assert set(batches) == {LANE_TOPICS["odom"], LANE_TOPICS["ground_truth"], LANE_TOPICS["tracking_error"]}
    assert OdometryCodec.fill(OdometryCodec.new_message("robot1"), batches[LANE_TOPICS["ground_truth"]], 0) == sample
    got = TrackingErrorCodec.fill(TrackingErrorCodec.new_message("robot1"),
                                  _over_the_wire(batches[LANE_TOPICS["tracking_error"]]), 0)
    assert got == err


def test_tracking_error_rows_without_a_message_make_the_same_batch():
    """The row hook (a node's values, no message object) batches what the message would, and asks for the message
    only while the per-robot topic itself has a reader."""
    err = TrackingError(ex=0.01, ey=-0.02, eyaw=0.003, ex_map=0.1, ey_map=0.2, eyaw_map=0.3, x_ref=1.0, y_ref=2.0,
                        yaw_ref=3.0)
    err.header.stamp, err.header.frame_id = time_msg(0.2), topics.MAP_FRAME
    values = tuple(getattr(err, name) for name in TrackingErrorCodec.VALUES)
    batches = []
    for how in ("message", "values"):
        _, _, bridge, (_, truth, error) = _recorded_graph(readers=1, echo=0)
        assert not hasattr(truth, ROW_HOOK)  # odometry rows come from messages only
        WIRE.clear()
        if how == "message":
            error.publish(err)
        else:
            assert getattr(error, ROW_HOOK)(err.header.stamp.sec, err.header.stamp.nanosec, values) is None
        assert bridge.flush() == 1 and len(WIRE) == 1  # the batch alone: no per-robot message
        batches.append(_over_the_wire(WIRE[0][1]))
    assert batches[0] == batches[1]
    assert TrackingErrorCodec.fill(TrackingErrorCodec.new_message("robot1"), batches[1], 0) == err
    # With a reader of /robot1/tracking_error (ros2 topic echo) the hook returns the send for the message, once.
    _, _, bridge, (_, _, error) = _recorded_graph(readers=1, echo=1)
    WIRE.clear()
    send = getattr(error, ROW_HOOK)(0, 200_000_000, values)
    assert send is not None
    send(err)
    assert [t for t, _ in WIRE] == ["/robot1/tracking_error"] and bridge.flush() == 1 and len(WIRE) == 2
    # Without a batch reader no row is kept.
    _, _, bridge, (_, _, error) = _recorded_graph(readers=0, echo=1)
    assert getattr(error, ROW_HOOK)(0, 200_000_000, values) is not None and bridge.flush() == 0


def test_a_per_robot_reader_still_gets_its_copies_next_to_the_batches():
    _, _, bridge, (_, truth, error) = _recorded_graph(readers=1, echo=1)  # a bag recorder and ros2 topic echo
    assert truth.get_subscription_count() == 2
    WIRE.clear()
    truth.publish(_odometry("robot1", 0.0, (0, 0, 0), 0, 0))
    assert [t for t, _ in WIRE] == ["/robot1/ground_truth"]
    assert bridge.flush() == 1


def test_without_batch_readers_the_lanes_are_as_without_batches():
    _, _, bridge, (_, truth, error) = _recorded_graph(readers=0, echo=0)
    assert truth.get_subscription_count() == 0 and error.get_subscription_count() == 0  # the nodes publish nothing
    bridge.drop("graph")
    assert bridge.flush() == 0
