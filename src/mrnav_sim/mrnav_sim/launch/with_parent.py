"""``python -m mrnav_sim.launch.with_parent PID MODULE [ARGS ...]``: ``python -m MODULE ARGS`` that dies with process PID.

``launch/mission.launch.py`` starts its nodes through this. ``ros2 launch`` stops them on Ctrl-C (SIGINT);
on SIGTERM it exits at once and leaves them running (upstream ``launch``: "using SIGTERM can result in
orphaned processes"). Here the kernel sends SIGTERM to the node when the process that started it ends
(``PR_SET_PDEATHSIG``, as the launcher's own children get, :mod:`mrnav_sim.launch.processes`), and a node
whose parent is already gone does not start: PID, the process that starts it, is told on the command line, as
it may have ended while this interpreter was still starting (its orphan's parent is then another process).
"""
from __future__ import annotations

import ctypes
import os
import runpy
import signal
import sys

_PR_SET_PDEATHSIG = 1


def main() -> int:
    if len(sys.argv) < 3 or not sys.argv[1].isdigit():
        print("usage: python -m mrnav_sim.launch.with_parent PID MODULE [ARGS ...]", file=sys.stderr)
        return 2
    parent = int(sys.argv.pop(1))
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:  # (no prctl: the node runs without the guard)
        pass
    if os.getppid() != parent:  # the parent ended before the guard was set (or this was not started by it)
        return 1
    module = sys.argv[1]
    sys.argv = [module, *sys.argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
