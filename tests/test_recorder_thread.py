"""The launcher's bag recorder on its own thread and executor: what it records, and that it never runs on the caller's.

A talker on the test's executor publishes; the recorder runs in a :class:`RecorderThread` of the same context (as
in the launcher, where the mission monitor keeps the launcher's executor). Waits are on conditions; the timeouts
only bound a hang.
"""
from __future__ import annotations

import sys
import threading

import pytest

from rosutil import spin_until

HANG_GUARD = 60.0  # [s] only bounds a hang
N = 200  # messages the talker publishes


@pytest.fixture()
def ros(ros_domain_id):
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    if ctx.ok():
        rclpy.shutdown(context=ctx)


def test_the_thread_records_everything_and_never_on_the_callers_thread(ros, tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from mrnav_sim.record.bag_file import BagWriter
    from mrnav_sim.record.bag_recorder import BagRecorder
    from mrnav_sim.record.recorder_thread import RecorderThread

    talker = rclpy.create_node("talker", context=ros)
    qos = QoSProfile(depth=N, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    pub = talker.create_publisher(Clock, "/chatter", qos)
    executor = SingleThreadedExecutor(context=ros)
    executor.add_node(talker)
    writer = BagWriter(tmp_path / "bag")
    threads: set = set()
    write = writer.write

    def on_write(topic, stamp_ns, data):
        threads.add(threading.current_thread().name)
        write(topic, stamp_ns, data)

    writer.write = on_write
    rec = BagRecorder(rclpy.create_node("recorder", context=ros, start_parameter_services=False), writer)
    switch_interval = sys.getswitchinterval()
    worker = RecorderThread(rec, ros, period=3600.0)  # looks for topics only when asked (and once at the start)
    try:
        spin_until(executor, lambda: worker.discover_now() and "/chatter" in rec.topics, HANG_GUARD,
                   "the recorder subscribed /chatter once asked")
        spin_until(executor, lambda: pub.get_subscription_count() >= 1, HANG_GUARD, "the recorder matched")
        for k in range(N):
            pub.publish(Clock(clock=rclpy.time.Time(seconds=k).to_msg()))
        spin_until(executor, lambda: writer.counts.get("/chatter", 0) >= N, HANG_GUARD, "every message taken")
        assert worker.settle(quiet=0.2, timeout=HANG_GUARD)
    finally:
        worker.stop()
    assert not worker.alive and worker.error is None
    assert sys.getswitchinterval() == switch_interval, "the process's GIL switch interval is given back"
    assert writer.counts["/chatter"] == N, "none lost, none twice"
    assert threads == {"mrnav-recorder"}, "messages were written on another thread than the recorder's"
    assert not worker.discover_now(timeout=0.1), "a stopped thread answers no request"
    rec.close()
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/chatter")
        got = [reader.deserialize(raw, conn.msgtype).clock.sec for _, _, raw in reader.messages(connections=[conn])]
    assert got == list(range(N)), "in the order published"


def test_an_error_on_the_thread_is_kept_for_the_launcher_and_ends_it(ros, tmp_path):
    import rclpy

    from mrnav_sim.record.bag_file import BagWriter
    from mrnav_sim.record.bag_recorder import BagRecorder
    from mrnav_sim.record.recorder_thread import RecorderThread

    rec = BagRecorder(rclpy.create_node("recorder2", context=ros, start_parameter_services=False),
                      BagWriter(tmp_path / "bag"))

    def broken():
        raise RuntimeError("graph query failed")

    rec.discover = broken
    worker = RecorderThread(rec, ros, period=0.0)
    worker._thread.join(HANG_GUARD)
    assert not worker.alive and isinstance(worker.error, RuntimeError)
    assert worker.settle(quiet=0.2, timeout=1.0), "a dead thread has nothing left to take"
    worker.stop()
    rec.close()


def test_the_heap_is_frozen_for_the_collector_once_step_messages_flow_and_thawed_at_the_stop(ros, tmp_path):
    """Simulated time runs (the recorder took a per-robot step message): the thread freezes the process's objects,
    so that a full collection no longer scans the launcher's whole heap in the mission; stop() thaws them."""
    import gc
    import time

    import rclpy

    from mrnav_sim.record.bag_file import BagWriter
    from mrnav_sim.record.bag_recorder import BagRecorder
    from mrnav_sim.record.recorder_thread import RecorderThread

    assert gc.get_freeze_count() == 0
    rec = BagRecorder(rclpy.create_node("recorder3", context=ros, start_parameter_services=False),
                      BagWriter(tmp_path / "bag"))
    worker = RecorderThread(rec, ros, period=3600.0)
    try:
        assert worker.discover_now(timeout=HANG_GUARD)
        assert not worker.frozen and gc.get_freeze_count() == 0, "nothing frozen before simulated time runs"
        rec.lane_traffic = True  # as the first batch or per-robot step message sets it
        end = time.monotonic() + HANG_GUARD
        while not worker.frozen and time.monotonic() < end:
            worker.discover_now(timeout=1.0)
        assert worker.frozen and gc.get_freeze_count() > 1000
    finally:
        worker.stop()
        rec.close()
    assert not worker.frozen and gc.get_freeze_count() == 0, "the objects are given back to the collector"
