"""Whole graph in ``--compose none`` with every process above participant slot 31 (LOCALHOST discovery).

rmw_fastrtps (Jazzy) announces a participant on ``127.0.0.1`` to the discovery ports of slots 0 to 31 only, so
two participants that both sit at slot 32 or above never meet (50 robots in ``none``: 22 controllers never got
their plan). Instead of starting 50 processes, this test holds the UDP ports of slots 0 to 31 of its domain
itself (plain sockets, no DDS), so the launcher and its four processes (planner, simulator, one controller) take
slots 32 to 35: without the launcher's discovery profile nothing is ever discovered (the mission is not ready
when ``--timeout`` expires); with it the mission completes.
"""
from __future__ import annotations

import re
import socket

import pytest

from mrnav_sim.ros.discovery_profile import RMW_LOCALHOST_RANGE, discovery_port

from test_graph_exits import DATA, bringup, node_log


@pytest.fixture(scope="module")
def low_slots_held(ros_domain_id):
    """Both UDP ports (discovery, user data) of slots 0 to 31 of the module's domain, bound here."""
    socks = []
    try:
        for slot in range(RMW_LOCALHOST_RANGE):
            for port in (discovery_port(ros_domain_id, slot), discovery_port(ros_domain_id, slot) + 1):
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(sock)
                sock.bind(("0.0.0.0", port))
        yield ros_domain_id
    finally:
        for sock in socks:
            sock.close()


def test_participants_above_slot_31_meet_only_with_the_profile(tmp_path, python_exe, ros_env, low_slots_held):
    domain = low_slots_held
    scenario = ("--scenario", str(DATA / "short_line.yaml"), "--compose", "none", "--no-bag")

    # Control: the profile turned off. The planner publishes its plan, but no participant finds another: the
    # launcher never sees the plan nor the controller's status.
    code, out, metrics = bringup(python_exe, {**ros_env, "MRNAV_DISCOVERY_PROFILE": "0"}, domain, tmp_path / "off",
                                 *scenario, "--timeout", "20")
    assert "MRNAV_DISCOVERY_PROFILE=0" in out
    assert code == 1, out
    assert "not ready after 20 s: plans 0/1, controllers ready 0/1" in metrics["failures"]["mission"], metrics
    assert "published 1 plan(s)" in node_log(tmp_path / "off", "planner")

    # The launcher saw the 32 slots in use (or more: another process's socket pair may sit above them) and
    # lists those, its 4 participants and 16 spare slots.
    code, out, metrics = bringup(python_exe, ros_env, domain, tmp_path / "on", *scenario, "--timeout", "120")
    assert code == 0, out
    seen = re.search(rf"discovery slots needed on domain {domain} \(4 DDS participants of this run, (\d+) slot\(s\) "
                     rf"already in use, .*local discovery peers for slots 0 to (\d+)", out)
    assert seen, out
    occupied, last = int(seen.group(1)), int(seen.group(2))
    assert occupied >= RMW_LOCALHOST_RANGE and last == min(occupied + 4 + 16, 120) - 1
    profile = tmp_path / "on" / "logs" / "fastdds_discovery.xml"
    assert f"<port>{discovery_port(domain, last)}</port>" in profile.read_text()
    assert metrics["all_reached"] and metrics["robots"][0]["missed_deadlines"] == 0
