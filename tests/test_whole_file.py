"""Outputs written whole or not at all (``mrnav_sim.launch.whole_file``), and the commands' words when a disk is full.

A full disk left a truncated, invalid plan JSON where a plan had been asked for, after a Python traceback."""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

import pytest

from mrnav_sim.launch.whole_file import write_text_whole, written_whole

ROOT = Path(__file__).resolve().parents[1]


def test_a_write_that_fails_half_way_leaves_the_earlier_file_and_no_temporary_one(tmp_path):
    out = tmp_path / "plan.json"
    out.write_text("the earlier plan\n")

    def half_then_full(tmp):
        tmp.write_text('{"robots": [')  # part of it, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError):
        with written_whole(out) as tmp:
            half_then_full(tmp)
    assert out.read_text() == "the earlier plan\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]
    write_text_whole(out, "the new plan\n")
    assert out.read_text() == "the new plan\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_the_temporary_file_keeps_the_suffix_and_a_device_is_written_in_place(tmp_path):
    with written_whole(tmp_path / "fig.png") as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path and tmp.name != "fig.png"  # (matplotlib's format)
        tmp.write_bytes(b"x")
    assert (tmp_path / "fig.png").read_bytes() == b"x"
    with written_whole("/dev/null") as tmp:  # renaming onto it would replace the device
        assert str(tmp) == "/dev/null"
        tmp.write_text("gone")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full (always full)")
def test_plan_says_it_cannot_write_a_full_disk_and_exits_2(capsys):
    from mrnav_planner.plan import main

    assert main([str(ROOT / "config" / "swap_two_robots.yaml"), "--out", "/dev/full"]) == 2
    assert "error: cannot write /dev/full: No space left on device" in capsys.readouterr().err


def test_plan_writes_its_json_whole(tmp_path):
    from mrnav_planner.plan import main

    out = tmp_path / "o.json"
    assert main([str(ROOT / "config" / "swap_two_robots.yaml"), "--out", str(out)]) == 0
    assert [r["name"] for r in json.loads(out.read_text())["robots"]] == ["robot1", "robot2"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.json"]
