"""Start, watch and stop the node processes of a run (the part of ``launch`` that mrnav needs).

Every child runs the venv's Python in its own process group, its output sent
to a log file, and dies with the launcher: ``PR_SET_PDEATHSIG`` makes the
kernel send it SIGTERM if the launcher itself is killed, so no orphan
survives even a ``kill -9`` of the launcher.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass
    os.setpgrp()


@dataclass
class NodeSpec:
    """One node process: ``python -m <module> [args] --ros-args <ros_args>``."""

    name: str
    module: str
    ros_args: Sequence[str] = ()
    robot: Optional[str] = None  # the robot this node serves (controllers)
    critical: bool = True        # the mission fails at once if a critical node dies
    args: Sequence[str] = ()     # program arguments before ``--ros-args`` (the container's ``--spec FILE``)
    robots: tuple[str, ...] = ()  # every robot whose controller runs in this process (a container)
    members: tuple[str, ...] = ()  # the names of the nodes a container runs (empty: the process is one node)

    def runs(self, node: str) -> bool:
        """True when this process runs the node the launcher calls ``node`` (``planner``, ``controller_r1``...)."""
        return node == self.name or node in self.members

    def serves(self, robot: str) -> bool:
        """True when this process runs the controller of ``robot``."""
        return robot == self.robot or robot in self.robots


@dataclass
class NodeProcess:
    spec: NodeSpec
    popen: subprocess.Popen
    log_path: Path
    started: float = field(default_factory=time.monotonic)
    reported_dead: bool = False

    @property
    def pid(self) -> int:
        return self.popen.pid

    def returncode(self) -> Optional[int]:
        return self.popen.poll()

    def describe_exit(self) -> str:
        code = self.popen.returncode
        if code is None:
            return "running"
        if code < 0:
            try:
                return f"killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"killed by signal {-code}"
        return f"exited with code {code}"


class ProcessGroup:
    """The node processes of one run."""

    def __init__(self, env: dict, log_dir: Path, python: str = sys.executable) -> None:
        self.env = env
        self.log_dir = Path(log_dir)
        self.python = python
        self.procs: list[NodeProcess] = []
        self.last_peak_rss_mb: dict[str, float] = {}
        self.last_cpu_s: dict[str, float] = {}

    def start(self, spec: NodeSpec) -> NodeProcess:
        log_path = self.log_dir / f"{spec.name}.log"
        log = open(log_path, "w")
        cmd = [self.python, "-m", spec.module, *spec.args, "--ros-args", *spec.ros_args]
        popen = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 preexec_fn=_die_with_parent)
        log.close()
        proc = NodeProcess(spec=spec, popen=popen, log_path=log_path)
        self.procs.append(proc)
        return proc

    def write_manifest(self, path: Path) -> None:
        """Write ``{name: {pid, robot, command, log, robots, members}}`` of every child (for users and fault tests)."""
        import json

        doc = {p.spec.name: {"pid": p.pid, "robot": p.spec.robot, "command": list(p.popen.args),
                             "log": str(p.log_path), "robots": list(p.spec.robots) or ([p.spec.robot] if p.spec.robot
                                                                                     else []),
                             "members": list(p.spec.members) or [p.spec.name]}
               for p in self.procs}
        Path(path).write_text(json.dumps(doc, indent=2) + "\n")

    def newly_dead(self) -> list[NodeProcess]:
        """Processes that ended since the last call."""
        out = []
        for p in self.procs:
            if not p.reported_dead and p.returncode() is not None:
                p.reported_dead = True
                out.append(p)
        return out

    def peak_rss_mb(self) -> dict[str, float]:
        """Peak resident memory (VmHWM) of every live child [MiB]."""
        out = {}
        for p in self.procs:
            try:
                for line in Path(f"/proc/{p.pid}/status").read_text().splitlines():
                    if line.startswith("VmHWM:"):
                        out[p.spec.name] = int(line.split()[1]) / 1024.0
            except OSError:
                pass
        return out

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system) used so far by every live child [s]."""
        out = {}
        tick = os.sysconf("SC_CLK_TCK")
        for p in self.procs:
            try:
                fields = Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()
                out[p.spec.name] = (int(fields[11]) + int(fields[12])) / tick
            except (OSError, IndexError, ValueError):
                pass
        return out

    def stop_all(self, grace: float = 5.0) -> dict[str, str]:
        """SIGTERM every live child, wait up to ``grace`` s, then SIGKILL stragglers; return how each ended.

        SIGTERM, not SIGINT: a node still importing has no handler yet, and Python's default for SIGINT
        is a KeyboardInterrupt traceback, for SIGTERM a quiet exit. Nodes that run handle both alike.
        """
        self.last_peak_rss_mb = self.peak_rss_mb()
        self.last_cpu_s = self.cpu_seconds()
        for p in self.procs:
            if p.returncode() is None:
                try:
                    p.popen.send_signal(signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + grace
        for p in self.procs:
            remaining = max(0.0, deadline - time.monotonic())
            try:
                p.popen.wait(timeout=remaining)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()
        return {p.spec.name: p.describe_exit() for p in self.procs}

    def tracebacks(self) -> dict[str, str]:
        """Names of nodes whose log contains a Python traceback, with the last lines of it."""
        out = {}
        for p in self.procs:
            try:
                text = p.log_path.read_text(errors="replace")
            except OSError:
                continue
            if "Traceback (most recent call last)" in text:
                out[p.spec.name] = "\n".join(text.splitlines()[-8:])
        return out
