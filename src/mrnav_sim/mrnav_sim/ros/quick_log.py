"""Log lines of a node without rclpy's per-call source lookup: the same output for a fraction of the cost (ROS adapter).

rclpy's ``node.get_logger().info(text)`` identifies its caller on every call with ``inspect.getframeinfo``,
which reads the caller's source file (``linecache``, ``os.path.realpath``, a search of ``sys.modules``) for each
frame it walks: 0.5 to 0.7 ms per line here, in a process with the graph's modules loaded. With 100 robots in one
container the controllers' ``goal reached`` lines (all in the same lockstep step) cost 50 to 70 ms of that step,
and their ``new plan`` and start lines as much again before the start. :class:`QuickLogger` hands the line to the
same rcutils call rclpy ends with (``rclpy_logging_rcutils_log``: the console, the log file and ``/rosout``, with
the same logger name, severity, function, file and line), taking the caller from its frame's code object
(about 5 us). What it leaves out is what mrnav's nodes do not use: rclpy's filters (``once``,
``throttle_duration_sec``, ``skip_first``) and its refusal of a call site whose severity changes.
"""
from __future__ import annotations

import sys

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.impl.logging_severity import LoggingSeverity

SEVERITIES = {"debug": LoggingSeverity.DEBUG, "info": LoggingSeverity.INFO, "warn": LoggingSeverity.WARN,
              "warning": LoggingSeverity.WARN, "error": LoggingSeverity.ERROR, "fatal": LoggingSeverity.FATAL}
"""Level names (as rclpy's logger methods, ``warn`` and ``warning`` alike) -> rcutils severities."""


class QuickLogger:
    """``log(level, text)`` (and ``info``/``warning``/``error``...) on ``logger``, an rclpy ``RcutilsLogger``
    (``node.get_logger()``): what the logger's own method would print and publish, without its source lookup."""

    __slots__ = ("_logger", "name")

    def __init__(self, logger) -> None:
        self._logger = logger
        self.name = logger.name

    def log(self, level: str, text: str, _depth: int = 1) -> bool:
        """Log ``text`` at ``level`` (a key of :data:`SEVERITIES`) as from the caller ``_depth`` frames up;
        False when the logger's level is above it (nothing is logged)."""
        severity = SEVERITIES[level]
        if not self._logger.is_enabled_for(severity):
            return False
        frame = sys._getframe(_depth)
        code = frame.f_code
        _rclpy.rclpy_logging_rcutils_log(severity, self.name, str(text), code.co_name, code.co_filename,
                                         frame.f_lineno)
        return True

    def debug(self, text: str) -> bool:
        return self.log("debug", text, 2)

    def info(self, text: str) -> bool:
        return self.log("info", text, 2)

    def warning(self, text: str) -> bool:
        return self.log("warning", text, 2)

    warn = warning

    def error(self, text: str) -> bool:
        return self.log("error", text, 2)
