"""``main()`` plumbing shared by every mrnav node: spin until SIGINT/SIGTERM, exit cleanly, no traceback.

rclpy's own signal handler shuts the context down from another thread, which
races with a message being taken in the executor (seen here as RCLError or
"Unable to convert call argument" RuntimeErrors at Ctrl-C). mrnav nodes
therefore install plain Python handlers for SIGINT and SIGTERM that only set
a flag; the spin loop notices it within ``poll`` seconds and tears the node
down in order.
"""
from __future__ import annotations

import os
import signal
import sys
from typing import Callable, Optional

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


def make_executor(context=None):
    """The executor every mrnav node spins in.

    rclpy's C++ ``EventsExecutor`` (experimental in Jazzy) dispatches a
    callback for a small fraction of the cost of the Python
    ``SingleThreadedExecutor``, which rebuilds its wait set on every wake-up;
    in lockstep that cost is paid several times per robot and step. Set
    ``MRNAV_EXECUTOR=single_threaded`` to use the classic executor instead.
    """
    if os.environ.get("MRNAV_EXECUTOR", "events") != "single_threaded":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:  # older rclpy
            pass
    return SingleThreadedExecutor(context=context)


class StopFlag:
    """Set by SIGINT/SIGTERM (or by a node asking to stop)."""

    def __init__(self) -> None:
        self.stop = False
        self.signal: Optional[int] = None

    def __call__(self, signum, _frame) -> None:
        self.stop = True
        self.signal = signum


def spin_node(make_node: Callable[[], Node], name: str, args: Optional[list[str]] = None,
              fatal: tuple[type[BaseException], ...] = (ValueError,),
              on_exit: Optional[Callable[[Node], None]] = None, poll: float = 0.05) -> int:
    """Initialise rclpy, build the node, spin it until a signal, and return the process exit code.

    Returns 0 after SIGINT/SIGTERM; 2 when the node cannot be built because of
    its configuration (``fatal`` exceptions: the message is printed, no
    traceback); or the node's ``exit_code`` attribute when the node sets its
    ``stop_requested`` attribute to True to end by itself.
    """
    flag = StopFlag()
    previous = {s: signal.signal(s, flag) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: Optional[Node] = None
    code = 0
    executor = make_executor()
    try:
        try:
            node = make_node()
        except fatal as exc:
            print(f"{name}: {exc}", file=sys.stderr)
            return 2
        executor.add_node(node)
        while not flag.stop and not getattr(node, "stop_requested", False) and rclpy.ok():
            executor.spin_once(timeout_sec=poll)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            code = getattr(node, "exit_code", code) or code
            if on_exit is not None:
                try:
                    on_exit(node)
                except Exception:  # noqa: BLE001 - best effort on the way out
                    pass
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        if rclpy.ok():
            rclpy.shutdown()
        for s, handler in previous.items():
            # Ended by a signal: a repeated one (Ctrl-C reaches every process of the group, and ros2 launch sends
            # SIGINT again) must not kill the process on its way out (exit -2 instead of 0: "process has died").
            signal.signal(s, signal.SIG_IGN if flag.stop else handler)
    return code
