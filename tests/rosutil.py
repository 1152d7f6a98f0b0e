"""Helpers for tests that talk to real node processes: start/stop processes, spin until a condition."""
from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor


def spin_until(executor: SingleThreadedExecutor, predicate: Callable[[], bool], timeout: float,
               what: str = "condition") -> None:
    """Spin ``executor`` until ``predicate()`` holds; fail with ``what`` after ``timeout`` wall seconds.

    The timeout only bounds a hang: tests wait on conditions, never on fixed sleeps.
    """
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        executor.spin_once(timeout_sec=0.05)


class NodeProcess:
    """A node started as a real process (``python -m module --ros-args ...``), logs captured to a file."""

    def __init__(self, python: str, module: str, ros_args: Sequence[str], env: dict, log: Path,
                 extra_args: Sequence[str] = ()) -> None:
        self.log_path = log
        self._log = open(log, "w")
        cmd = [python, "-m", module, *extra_args, "--ros-args", *ros_args]
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> Optional[int]:
        """Send ``sig`` and wait; returns the exit code (kills after ``timeout``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()


def params(**values) -> list[str]:
    """``-p name:=value`` arguments for ``--ros-args``."""
    out: list[str] = []
    for key, value in values.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        out += ["-p", f"{key}:={value}"]
    return out


def make_executor(context, *nodes) -> SingleThreadedExecutor:
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    return executor


def process_of(out: Path, node: str) -> tuple[str, dict]:
    """``(process name, its nodes.json entry)`` of the process that ran ``node`` (``planner``, ``sim``,
    ``controller_<robot>``) in the run written to ``out``: the node itself, or the container holding it."""
    import json

    for name, entry in json.loads((Path(out) / "nodes.json").read_text()).items():
        if node in entry.get("members", [name]):
            return name, entry
    raise AssertionError(f"no process ran {node} (nodes.json of {out})")


__all__ = ["process_of", "NodeProcess", "spin_until", "params", "make_executor", "rclpy"]
