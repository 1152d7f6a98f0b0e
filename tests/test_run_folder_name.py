"""bringup's default run folder (runs/<date>-<time>-<scenario>): a long scenario name is cut, and a refused run
folder leaves no empty runs/ behind."""
from __future__ import annotations

from datetime import datetime
import os
from pathlib import Path

from mrnav_sim.launch import output_dir
from mrnav_sim.launch.output_dir import RUN_NAME_MAX, default_run_folder

WHEN = datetime(2026, 12, 17, 7, 16, 53)


def test_a_long_scenario_name_is_cut_with_a_digest(tmp_path):
    short = default_run_folder("paper-three-robots", root=tmp_path, now=WHEN)
    assert short == tmp_path / "20261217-071653-paper-three-robots"
    a = default_run_folder("s" * 300, root=tmp_path, now=WHEN)
    b = default_run_folder("s" * 299 + "t", root=tmp_path, now=WHEN)
    assert a.name.startswith("20261217-071653-" + "s" * 53 + "-") and len(a.name) == len("20261217-071653-") + 60
    assert a != b and len(b.name) == len(a.name)  # two long names alike at the start make two folders
    assert len(default_run_folder("ü" * 200, root=tmp_path, now=WHEN).name.encode()) <= 16 + RUN_NAME_MAX
    a.mkdir()  # a second run in the same second
    assert default_run_folder("s" * 300, root=tmp_path, now=WHEN) == a.with_name(a.name + "-2")
    assert os.pathconf(tmp_path, "PC_NAME_MAX") > len(a.name) + 10


def test_a_refused_run_folder_leaves_no_empty_runs_folder(tmp_path, monkeypatch, capsys):
    from mrnav_sim.launch.bringup import main as bringup_main

    repo = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(tmp_path)
    too_long = Path("runs") / ("x" * 300)  # as the old default made of a 300-character scenario name
    monkeypatch.setattr(output_dir, "default_run_folder", lambda name: too_long)
    assert bringup_main([str(repo / "config" / "paper_three_robots.yaml"), "--domain-id", "7", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err == f"bringup: the run folder {too_long}: cannot create the folder: File name too long\n", err
    assert not (tmp_path / "runs").exists()
