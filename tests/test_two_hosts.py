"""The graph split over two "hosts": two network namespaces joined by a veth pair (mrnav_sim.launch.netns).

The planner and simulator run in one namespace (``--only planner,sim``), the
controllers in the other (``--only controllers``), with DDS discovery opened to
the subnet (``--discovery subnet``); the lockstep start waits for the remote
controllers, and the mission must log exactly what a one-host run logs, on both
sides: the simulator's launcher records the bag (every step's record, odometry and
command, though the step bridge carries those between the hosts), the controllers'
launcher records none and takes the step records in batches (``/mrnav/fleet_steps``).
Skipped, with the reason, where namespaces cannot be made (no root, no iproute2).
"""
from __future__ import annotations

import json
import subprocess

import pytest

from mrnav_sim.launch import netns

from conftest import CONFIG, REPO

PAPER = CONFIG / "paper_three_robots.yaml"
HANG_GUARD = 240.0  # [s] only bounds a hang; never a performance assertion

_REASON = netns.unavailable_reason()
needs_netns = pytest.mark.skipif(_REASON is not None, reason=f"network namespaces cannot be made: {_REASON}")


def _bringup(python_exe, out, domain, *extra) -> list[str]:
    return [python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(PAPER), "--out", str(out), "--domain-id",
            str(domain), "--no-plots", "--quiet", "--timeout", "180", *extra]


def _finish(procs: dict, logs: dict) -> dict:
    """Wait for every process (killing them all after the hang guard); return their exit codes."""
    codes = {}
    try:
        for side, proc in procs.items():
            codes[side] = proc.wait(timeout=HANG_GUARD)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        for fh in logs.values():
            fh.close()
    return codes


@needs_netns
def test_namespaces_are_removed_also_after_a_failure():
    hosts = netns.TwoHosts(tag=4242)
    with pytest.raises(RuntimeError):
        with hosts:
            assert hosts.exists()
            raise RuntimeError("a failing test body")
    assert not hosts.exists()


@needs_netns
def test_paper_mission_over_two_hosts_matches_one_host(tmp_path, python_exe, ros_env, ros_domain_id):
    one = subprocess.run(_bringup(python_exe, tmp_path / "one", ros_domain_id), env=ros_env, cwd=REPO,
                         capture_output=True, text=True, timeout=HANG_GUARD)
    assert one.returncode == 0, one.stdout + one.stderr
    env = {k: v for k, v in ros_env.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    hosts = netns.TwoHosts()
    with hosts:
        logs = {side: open(tmp_path / f"{side}.log", "w") for side in "ab"}
        parts = {"a": ("--only", "planner,sim"), "b": ("--only", "controllers", "--no-bag")}
        procs = {side: subprocess.Popen(hosts.command(side, _bringup(python_exe, tmp_path / side, ros_domain_id,
                                                                     "--discovery", "subnet", *parts[side])),
                                        env=env, cwd=REPO, stdout=logs[side], stderr=subprocess.STDOUT)
                 for side in "ab"}
        codes = _finish(procs, logs)
        stats = subprocess.run(["ip", "-n", hosts.names["a"], "-s", "-j", "link", "show", hosts.links["a"]],
                               capture_output=True, text=True).stdout
    assert not hosts.exists()
    out = {side: (tmp_path / f"{side}.log").read_text() for side in "ab"}
    assert codes == {"a": 0, "b": 0}, out
    # The simulator's host starts no controller, yet its start gate saw all three (from the other host).
    assert "all 3 plans received and controllers ready" in out["a"]
    # The per-step messages crossed in batches (the step bridge, the default of a split graph), both ways.
    logs_a, logs_b = ((tmp_path / side / "logs" / "graph.log").read_text() for side in "ab")
    assert "wheel_cmd of robot1, robot2, robot3 from batches" in logs_a, logs_a[-2000:]
    assert "odom of robot1, robot2, robot3 from batches" in logs_b, logs_b[-2000:]
    # The graph really ran over the veth pair (no shortcut through this host's loopback).
    received = json.loads(stats)[0]["stats64"]["rx"]["bytes"]
    assert received > 100_000
    nodes_a = json.loads((tmp_path / "a" / "nodes.json").read_text())
    nodes_b = json.loads((tmp_path / "b" / "nodes.json").read_text())
    assert not [r for n in nodes_a.values() for r in n["robots"]]  # no controller on the simulator's host
    assert sorted(r for n in nodes_b.values() for r in n["robots"]) == ["robot1", "robot2", "robot3"]
    reference = json.loads((tmp_path / "one" / "metrics.json").read_text())
    for side in "ab":  # both launchers observe the whole mission
        metrics = json.loads((tmp_path / side / "metrics.json").read_text())
        assert metrics["all_reached"] is True and metrics["collisions"] == []
        assert metrics["min_robot_separation_m"] == pytest.approx(reference["min_robot_separation_m"], abs=1e-9)
    for robot in ("robot1", "robot2", "robot3"):
        first = (tmp_path / "one" / f"{robot}.csv").read_text().splitlines()
        for side in "ab":  # a: records taken one by one; b: in batches
            split = (tmp_path / side / f"{robot}.csv").read_text().splitlines()
            n = min(len(first), len(split))
            assert abs(len(first) - len(split)) <= 5 and n > 100
            assert first[:n] == split[:n], f"{robot}: the two-host run ({side}) differs from the one-host run"
    assert not (tmp_path / "b" / "bag").exists()
    _assert_bag_has_every_step(tmp_path / "a")
    # the simulator's side's bag makes that side's results again (python -m mrnav_sim.report)
    report = tmp_path / "report_a"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(tmp_path / "a"), "--out", str(report),
                           "--no-plots"], capture_output=True, text=True, timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert json.loads((report / "metrics.json").read_text()) == json.loads((tmp_path / "a" / "metrics.json").read_text())
    for robot in ("robot1", "robot2", "robot3"):
        assert (report / f"{robot}.csv").read_text() == (tmp_path / "a" / f"{robot}.csv").read_text(), robot


def _assert_bag_has_every_step(out) -> None:
    """The bag of a split graph's simulator side holds every step's record, odometry and command (the bridge
    carries those between the hosts, and sends the per-robot copies only to such listeners)."""
    from rosbags.highlevel import AnyReader

    rows = len((out / "robot1.csv").read_text().splitlines()) - 1
    with AnyReader([out / "bag"]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert "/mrnav/fleet_steps" not in conns and "/mrnav/bridge/odom" not in conns

        def steps_of(topic, stamp):
            conn = conns[topic]
            return [stamp(reader.deserialize(raw, conn.msgtype)) for _, _, raw in reader.messages(connections=[conn])]

        steps = steps_of("/mrnav/fleet_step", lambda m: int(m.step))
        assert steps == list(range(len(steps))) and len(steps) >= rows > 100
        for robot in ("robot1", "robot2", "robot3"):
            for leaf in ("odom", "wheel_cmd"):
                stamped = steps_of(f"/{robot}/{leaf}", lambda m: round((m.header.stamp.sec
                                                                       + 1e-9 * m.header.stamp.nanosec) / 0.1))
                missing = sorted(set(steps) - set(stamped))
                assert sorted(set(stamped))[:len(steps)] == steps, \
                    f"/{robot}/{leaf}: steps {missing[:10]} of 0..{len(steps) - 1} missing in the bag"
