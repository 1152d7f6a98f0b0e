"""In-process hand-off between the nodes of one container (mrnav_sim.ros.local_delivery), on real rclpy nodes."""
from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")

from mrnav_msgs.msg import WheelVelocities  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

from mrnav_sim.ros import topics  # noqa: E402
from mrnav_sim.ros.local_delivery import LocalDelivery  # noqa: E402
from rosutil import spin_until  # noqa: E402


@pytest.fixture
def pair(rclpy_context):
    """A 'simulator' and a 'controller' node in one context, their odom/command/status endpoints, wired."""
    sim = Node("sim", context=rclpy_context)
    ctl = Node("controller", namespace="r1", context=rclpy_context)
    got = {"odom": [], "cmd": [], "latched": []}
    reply = []  # the command the controller answers each odometry sample with, if any
    odom_pub = sim.create_publisher(Odometry, "/r1/odom", topics.STREAM)
    sim.create_subscription(WheelVelocities, "/r1/wheel_cmd", got["cmd"].append, topics.STREAM)
    latched_pub = sim.create_publisher(Odometry, "/r1/latched", topics.LATCHED)
    cmd_pub = ctl.create_publisher(WheelVelocities, "wheel_cmd", topics.STREAM)

    def on_odom(msg):
        got["odom"].append(msg)
        for cmd in reply:
            cmd_pub.publish(cmd)

    ctl.create_subscription(Odometry, "odom", on_odom, topics.STREAM)
    ctl.create_subscription(Odometry, "latched", got["latched"].append, topics.LATCHED)
    local = LocalDelivery()
    wired = local.wire([("sim", sim), ("ctl", ctl)])
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(sim)
    executor.add_node(ctl)
    yield dict(sim=sim, ctl=ctl, got=got, reply=reply, odom_pub=odom_pub, cmd_pub=cmd_pub, latched_pub=latched_pub, local=local,
               wired=wired, executor=executor, context=rclpy_context)
    executor.shutdown()
    local.release()
    sim.destroy_node()
    ctl.destroy_node()


def test_volatile_topics_are_handed_over_in_order_and_latched_ones_stay_on_dds(pair):
    assert pair["wired"] == ["/r1/odom", "/r1/wheel_cmd"]
    # The wired subscriptions stay on the graph (DDS matches them) but are off the executor.
    spin_until(pair["executor"], lambda: pair["odom_pub"].get_subscription_count() == 1
               and pair["latched_pub"].get_subscription_count() == 1, 10.0, "the subscriptions to be matched")
    assert pair["sim"].count_subscribers("/r1/odom") == 1
    assert [s.topic_name for s in pair["ctl"].subscriptions] == ["/r1/latched"]
    odoms = [Odometry() for _ in range(3)]
    for k, msg in enumerate(odoms):
        msg.header.stamp.sec = k
        pair["odom_pub"].publish(msg)
    assert pair["got"]["odom"] == [] and pair["local"].pending == 3   # queued, not called inside publish()
    cmd = WheelVelocities(left=0.25)
    # A callback's own publications are delivered on the next round, not in the same one (no recursion).
    pair["reply"].append(cmd)
    assert pair["local"].deliver() == 3
    assert [m is o for m, o in zip(pair["got"]["odom"], odoms)] == [True] * 3   # the publisher's own objects
    assert pair["got"]["cmd"] == [] and pair["local"].pending == 3
    pair["local"].deliver()
    assert pair["got"]["cmd"] == [cmd] * 3
    latched = Odometry()
    pair["latched_pub"].publish(latched)
    spin_until(pair["executor"], lambda: pair["got"]["latched"], 10.0, "the latched sample through DDS")


def test_an_observer_outside_the_container_gets_every_message_through_dds_and_the_wired_one_once(pair, ros_domain_id):
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    observer = Node("observer", context=ctx)
    seen = []
    observer.create_subscription(Odometry, "/r1/odom", seen.append, topics.STREAM)
    obs_exec = SingleThreadedExecutor(context=ctx)
    obs_exec.add_node(observer)
    try:
        spin_until(obs_exec, lambda: pair["odom_pub"].get_subscription_count() == 2, 10.0, "the observer to match")
        for k in range(5):
            msg = Odometry()
            msg.header.stamp.sec = k
            pair["odom_pub"].publish(msg)
        spin_until(obs_exec, lambda: len(seen) == 5, 10.0, "5 odometry samples at the observer")
        for _ in range(20):  # whatever DDS has queued for the wired subscription must not reach its callback
            pair["executor"].spin_once(timeout_sec=0.01)
        pair["local"].deliver()
        assert [m.header.stamp.sec for m in seen] == list(range(5))
        assert [m.header.stamp.sec for m in pair["got"]["odom"]] == list(range(5))
    finally:
        obs_exec.shutdown()
        observer.destroy_node()
        rclpy.shutdown(context=ctx)


def test_a_dropped_node_gets_its_subscriptions_back_and_no_more_deliveries(pair):
    pair["odom_pub"].publish(Odometry())
    pair["local"].drop("ctl")
    assert pair["local"].deliver() == 0
    assert sorted(s.topic_name for s in pair["ctl"].subscriptions) == ["/r1/latched", "/r1/odom"]
    pair["cmd_pub"].publish(WheelVelocities())  # the simulator's side stays wired
    assert pair["local"].deliver() == 1 and len(pair["got"]["cmd"]) == 1
