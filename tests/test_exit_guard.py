"""The launcher ends once its results are written, whatever its teardown does (:mod:`mrnav_sim.launch.exit_guard`).

Once under CI load a launcher printed its report, stopped its container and did not end for over 240 s. Here a
teardown is made to hang where the middleware's can, in native code holding the GIL (``ctypes.PyDLL``'s ``pause()``:
neither a Python thread nor a signal handler runs then), and the process must still end. The waits are hang
guards, never performance assertions.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import CONFIG, REPO

HANG_GUARD = 120.0  # [s] only bounds a hang
HANG_IN_NATIVE_CODE = "import ctypes; ctypes.PyDLL(None).pause()"  # blocks for good, the GIL held


def _python(code: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG_GUARD,
                          env=env)


def test_a_teardown_stuck_in_native_code_holding_the_gil_ends_the_process_with_its_stacks():
    proc = _python("from mrnav_sim.launch import exit_guard\n"
                   "def teardown():\n"
                   f"    {HANG_IN_NATIVE_CODE}\n"
                   "exit_guard.arm(0.5)\n"
                   "teardown()\n")
    assert proc.returncode == 1, proc.stderr
    assert "Timeout" in proc.stderr and "in teardown" in proc.stderr, proc.stderr  # where it hung, for the report


def test_a_disarmed_guard_leaves_the_process_alone():
    proc = _python("import time\n"
                   "from mrnav_sim.launch import exit_guard\n"
                   "exit_guard.arm(0.2)\n"
                   "exit_guard.disarm()\n"
                   "time.sleep(0.6)\n"
                   "print('went on')\n")
    assert proc.returncode == 0 and proc.stdout == "went on\n", proc.stderr


def test_leave_ends_with_the_code_and_the_output_flushed_without_the_interpreters_finalization():
    # a thread that never ends and is not a daemon: the interpreter's finalization would wait for it for good
    proc = _python("import sys, threading\n"
                   "from mrnav_sim.launch.exit_guard import leave\n"
                   "threading.Thread(target=threading.Event().wait).start()\n"
                   "print('report', end='')\n"
                   "sys.stderr.write('note')\n"
                   "leave(3)\n")
    assert (proc.returncode, proc.stdout, proc.stderr) == (3, "report", "note")


def test_the_guard_limit_comes_from_the_environment_when_it_is_a_positive_number(monkeypatch):
    from mrnav_sim.launch.exit_guard import TEARDOWN_S, teardown_limit

    monkeypatch.delenv("MRNAV_TEARDOWN_S", raising=False)
    assert teardown_limit() == TEARDOWN_S
    for text, limit in (("3.5", 3.5), ("0", TEARDOWN_S), ("-1", TEARDOWN_S), ("soon", TEARDOWN_S)):
        monkeypatch.setenv("MRNAV_TEARDOWN_S", text)
        assert teardown_limit() == limit


def test_a_launcher_whose_teardown_hangs_still_exits_after_its_report(tmp_path, python_exe, ros_env, ros_domain_id):
    """The launcher's rclpy.shutdown hangs in native code (a shim, in the launcher only, not in its container): the
    run, refused as not ready after --timeout, still writes its results, prints its report and ends (exit 1, with
    the stack of the hang on stderr) instead of hanging after its report."""
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "sitecustomize.py").write_text(
        "import sys\n"
        "if 'mrnav_sim.bringup' in sys.orig_argv:\n"
        "    import rclpy\n"
        "    def _hanging_shutdown(*args, **kwargs):\n"
        f"        {HANG_IN_NATIVE_CODE}\n"
        "    rclpy.shutdown = _hanging_shutdown\n")
    env = dict(ros_env, MRNAV_TEARDOWN_S="2",
               PYTHONPATH=os.pathsep.join(filter(None, [str(shim), ros_env.get("PYTHONPATH")])))
    out = tmp_path / "run"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(CONFIG / "paper_three_robots.yaml"),
                           "--out", str(out), "--domain-id", str(ros_domain_id), "--only", "controllers", "--no-bag",
                           "--no-plots", "--quiet", "--timeout", "3"], env=env, cwd=REPO, capture_output=True,
                          text=True, timeout=HANG_GUARD)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert f"results in {out}" in proc.stdout, proc.stdout  # the report came first
    assert "Timeout" in proc.stderr and "_hanging_shutdown" in proc.stderr, proc.stderr
    failures = json.loads((out / "metrics.json").read_text())["failures"]
    assert failures["mission"].startswith("not ready after 3 s"), failures
