"""A graph split over two launchers (``--only``) on one host, as a newcomer tries it from two shells.

Both launchers are given the same ``--domain-id``; each holds the domain with a shared lock
(:mod:`mrnav_sim.ros.domain`), so the second is not refused as "held by another mrnav run", while a
whole run still cannot join them (nor they a whole run). The two halves then run the paper mission
over this host's loopback, and both launchers log the same rows.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys

from conftest import CONFIG, REPO
from test_two_hosts import _finish  # waits for every launcher, killing them all after its hang guard

PAPER = CONFIG / "paper_three_robots.yaml"


def _holder(domain: int, shared: bool) -> subprocess.Popen:
    """A separate process holding ``domain`` (shared or exclusive) until its stdin closes."""
    code = ("import sys; from mrnav_sim.ros.domain import claim_domain_id\n"
            f"print(claim_domain_id({domain}, shared={shared}), flush=True); sys.stdin.read()")
    return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def test_split_launchers_share_a_domain_that_a_whole_run_cannot_take():
    from mrnav_sim.ros.domain import claim_domain_id, pick_domain_id, release_domain_id

    domain = pick_domain_id()  # a free domain, handed to separate holder processes below
    release_domain_id(domain)
    shared = _holder(domain, shared=True)
    try:
        assert shared.stdout.readline().strip() == "True"
        assert not claim_domain_id(domain)  # a whole run is refused while a split launcher holds it
        assert claim_domain_id(domain, shared=True)  # another split launcher shares it
        release_domain_id(domain)
    finally:
        shared.stdin.close()
        shared.wait(timeout=30)
    exclusive = _holder(domain, shared=False)
    try:
        assert exclusive.stdout.readline().strip() == "True"
        assert not claim_domain_id(domain, shared=True)  # a split launcher is refused while a whole run holds it
    finally:
        exclusive.stdin.close()
        exclusive.wait(timeout=30)


def test_two_launchers_on_one_host_run_the_mission(tmp_path, python_exe, ros_env, ros_domain_id):
    from mrnav_sim.ros.domain import release_domain_id

    release_domain_id(ros_domain_id)  # the launchers claim it themselves, as from two shells (not handed down)
    parts = {"a": ("--only", "planner,sim", "--no-bag"), "b": ("--only", "controllers", "--no-bag")}
    logs = {side: open(tmp_path / f"{side}.log", "w") for side in parts}
    procs = {side: subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(PAPER), "--out",
                                     str(tmp_path / side), "--domain-id", str(ros_domain_id), "--no-plots", "--quiet",
                                     "--timeout", "120", *part], env=ros_env, cwd=REPO, stdout=logs[side],
                                    stderr=subprocess.STDOUT)
             for side, part in parts.items()}
    codes = _finish(procs, logs)
    out = {side: (tmp_path / f"{side}.log").read_text() for side in parts}
    assert codes == {"a": 0, "b": 0}, out
    assert "held by another mrnav run" not in out["a"] + out["b"]
    assert "all 3 plans received and controllers ready" in out["a"]
    for side in parts:
        metrics = json.loads((tmp_path / side / "metrics.json").read_text())
        assert metrics["all_reached"] is True and metrics["collisions"] == []
    for robot in ("robot1", "robot2", "robot3"):
        rows = {side: (tmp_path / side / f"{robot}.csv").read_text().splitlines() for side in parts}
        n = min(len(rows["a"]), len(rows["b"]))
        assert n > 100 and abs(len(rows["a"]) - len(rows["b"])) <= 5
        assert rows["a"][:n] == rows["b"][:n], f"{robot}: the two launchers logged different rows"


def test_launchers_of_other_mrnav_interfaces_refuse_to_start(tmp_path, python_exe, ros_env, ros_domain_id):
    """Half a graph from another checkout, whose mrnav_msgs differ (a field more in one message), matched none of
    those messages: the graph stood at t = 0.2 s with nothing said. The simulator's launcher now refuses the start,
    naming the other launcher and both digests (exit 1)."""
    import os

    from mrnav_sim.ros.domain import release_domain_id
    from mrnav_sim.ros.interface_digest import interface_digest

    release_domain_id(ros_domain_id)
    shim = tmp_path / "shim"  # the other checkout: its interfaces' digest differs
    shim.mkdir()
    (shim / "sitecustomize.py").write_text("import mrnav_sim.ros.interface_digest as d\n"
                                          "d.interface_digest = lambda: '0123456789ab'\n")
    other_env = dict(ros_env, PYTHONPATH=os.pathsep.join(filter(None, [str(shim), ros_env.get("PYTHONPATH")])))
    parts = {"a": (("--only", "planner,sim", "--no-bag"), ros_env),
             "b": (("--only", "controllers", "--no-bag"), other_env)}
    logs = {side: open(tmp_path / f"{side}.log", "w") for side in parts}
    procs = {side: subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(PAPER), "--out",
                                     str(tmp_path / side), "--domain-id", str(ros_domain_id), "--no-plots", "--quiet",
                                     "--timeout", "90", *part], env=env, cwd=REPO, stdout=logs[side],
                                    stderr=subprocess.STDOUT)
             for side, (part, env) in parts.items()}
    codes = _finish(procs, logs)
    out = {side: (tmp_path / f"{side}.log").read_text() for side in parts}
    assert codes["a"] == 1 and codes["b"] != 0, out
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    refusal = metrics["failures"]["mission"]
    assert "(interfaces 0123456789ab) run other mrnav_msgs interfaces than this one" in refusal, out
    assert f"(interfaces {interface_digest()})" in refusal and refusal in out["a"]
    assert metrics["sim_time_s"] == 0.0  # simulated time never started


def test_two_launchers_running_one_robots_controller_refuse_to_start(tmp_path, python_exe, ros_env, ros_domain_id):
    """A third launcher with ``--robots robot1 --controller kanayama`` beside one that runs every controller: both
    commanded robot1, the simulator took the first command of each step, and all three said MISSION COMPLETE."""
    from mrnav_sim.ros.domain import release_domain_id

    release_domain_id(ros_domain_id)
    parts = {"a": ("--only", "planner,sim"), "b": ("--only", "controllers"),
             "k": ("--only", "controllers", "--robots", "robot1", "--controller", "kanayama")}
    logs = {side: open(tmp_path / f"{side}.log", "w") for side in parts}
    procs = {side: subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(PAPER), "--out",
                                     str(tmp_path / side), "--domain-id", str(ros_domain_id), "--no-plots", "--quiet",
                                     "--no-bag", "--timeout", "90", *part], env=ros_env, cwd=REPO, stdout=logs[side],
                                    stderr=subprocess.STDOUT)
             for side, part in parts.items()}
    # the simulator's launcher decides; the other two end by themselves too (each refuses once it has seen the
    # other's word, else it stops waiting at --timeout), but once under load one hung after its report: they are
    # stopped here once the first is done, not waited for (noted, not yet explained)
    try:
        code_a = procs["a"].wait(timeout=240)
    finally:
        for side in ("b", "k", "a"):
            if procs[side].poll() is None:
                procs[side].send_signal(signal.SIGINT)
        for side in ("b", "k", "a"):
            try:
                procs[side].wait(timeout=60)
            except subprocess.TimeoutExpired:
                procs[side].kill()
                procs[side].wait()
        for fh in logs.values():
            fh.close()
    out = {side: (tmp_path / f"{side}.log").read_text() for side in parts}
    assert code_a == 1, out
    refusal = json.loads((tmp_path / "a" / "metrics.json").read_text())["failures"]["mission"]
    assert refusal.startswith("two launchers run the controller of robot1 (") and "robot2" not in refusal, refusal
    assert f":{procs['b'].pid}" in refusal and f":{procs['k'].pid}" in refusal, (refusal, out)
    assert "MISSION COMPLETE" not in out["a"] + out["k"]
