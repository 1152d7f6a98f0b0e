"""mrnav_sim.ros.quick_log: a node's log line through rcutils directly, as rclpy's logger would send it, minus the
source lookup (rclpy's reads the caller's source file on every call: 0.5 to 0.7 ms a line)."""
from __future__ import annotations

import inspect

import pytest
import rclpy
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.logging_severity import LoggingSeverity

from mrnav_sim.ros.quick_log import QuickLogger
from rosutil import spin_until


def test_a_line_reaches_rosout_with_name_severity_and_caller(rclpy_context, monkeypatch):
    node = rclpy.create_node("talker", namespace="/robot7", context=rclpy_context)
    listener = rclpy.create_node("listener", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(listener)
    got: list[Log] = []
    listener.create_subscription(Log, "/rosout", lambda m: got.append(m) if m.name == "robot7.talker" else None, 50)
    log = QuickLogger(node.get_logger())

    def no_source_lookup(*_a, **_k):
        raise AssertionError("QuickLogger must not look up the caller's source")

    monkeypatch.setattr(inspect, "getframeinfo", no_source_lookup)
    try:
        # /rosout is a plain topic: repeat the first line until the listener is matched and has it.
        spin_until(ex, lambda: log.info("warming up") and bool(got), 20.0, "a line on /rosout")
        node.get_logger().set_level(LoggingSeverity.WARN)
        assert log.info("below the level") is False
        text = "robot7: goal reached at 6.70 s"
        line = inspect.currentframe().f_lineno + 1
        assert log.warning(text) is True
        spin_until(ex, lambda: any(m.msg == text for m in got), 20.0, "the warning on /rosout")
        msg = next(m for m in got if m.msg == text)
        assert (msg.level, msg.name) == (Log.WARN, "robot7.talker")
        assert (msg.function, msg.file, msg.line) == ("test_a_line_reaches_rosout_with_name_severity_and_caller",
                                                      __file__, line)
        assert all(m.msg != "below the level" for m in got)
        assert log.log("error", "a fault") is True
        spin_until(ex, lambda: any(m.msg == "a fault" for m in got), 20.0, "the error on /rosout")
        assert next(m for m in got if m.msg == "a fault").level == Log.ERROR
    finally:
        ex.shutdown()
        node.destroy_node()
        listener.destroy_node()


def test_an_unknown_level_is_refused():
    with pytest.raises(KeyError):
        QuickLogger(rclpy.logging.get_logger("quick_log_test")).log("loud", "text")
