"""The range of ROS domain ids that runs pick from (mrnav_sim/ros/domain.py): 1..101 by default, MRNAV_DOMAIN_IDS
narrows it (a machine or network whose other ROS users hold some domains); a malformed value is refused, by the
launcher with exit 2 before it starts anything."""
from __future__ import annotations

import os
import subprocess

import pytest

from mrnav_sim.ros import domain

from conftest import CONFIG, REPO


def test_the_default_range_is_1_to_101():
    assert domain.domain_range({}) == (1, 101)
    assert domain.domain_range({"MRNAV_DOMAIN_IDS": "  "}) == (1, 101)


@pytest.mark.parametrize("text, got", [("201-216", (201, 216)), ("7", (7, 7)), (" 0-232 ", (0, 232))])
def test_the_variable_gives_a_range_or_one_id(text, got):
    assert domain.domain_range({"MRNAV_DOMAIN_IDS": text}) == got


@pytest.mark.parametrize("text", ["abc", "216-201", "0-300", "1-2-3", "-5", "1.5-3"])
def test_a_malformed_range_is_refused_with_the_variables_name(text):
    with pytest.raises(ValueError, match="MRNAV_DOMAIN_IDS"):
        domain.domain_range({"MRNAV_DOMAIN_IDS": text})


def test_pick_domain_id_claims_an_id_inside_the_range_and_never_one_this_process_holds(monkeypatch):
    """Two picks of one process give two domains (the second used to be the first again: a claim of a domain the
    process holds succeeds, and the shuffle of one seed tries the same order)."""
    monkeypatch.setenv("MRNAV_DOMAIN_IDS", "95-101")
    held = set(domain._held)
    got = [domain.pick_domain_id(seed=3), domain.pick_domain_id(seed=3)]
    try:
        assert all(95 <= d <= 101 for d in got) and got[0] != got[1]
        assert all(d in domain._held and d not in held for d in got)
    finally:
        for d in got:
            domain.release_domain_id(d)


def test_bringup_refuses_a_malformed_range_with_exit_2(python_exe, tmp_path):
    env = {**os.environ, "MRNAV_DOMAIN_IDS": "300-400"}
    env.pop("ROS_DOMAIN_ID", None)
    out = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(CONFIG / "swap_two_robots.yaml"),
                          "--out", str(tmp_path / "run")], capture_output=True, text=True, env=env, cwd=REPO,
                         timeout=120)
    assert out.returncode == 2, out.stderr[-800:]
    assert "MRNAV_DOMAIN_IDS='300-400'" in out.stderr
