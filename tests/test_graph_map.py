"""The whole graph on a scenario given as an occupancy-grid map (config/lab_map.yaml: a map_server YAML + PGM):
four robots through a door with no contact, and a run whose bag reads back without the map files."""
from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from mrnav_sim.model.scenario import load_scenario
from mrnav_sim.record.bag_run import read_run, run_metrics

from conftest import REPO

HANG_GUARD = 300.0  # [s] only bounds a hang


def test_map_scenario_runs_and_its_bag_needs_no_map_files(tmp_path, python_exe, ros_env, ros_domain_id):
    # a copy of the scenario and its map, removed after the run: the bag and the run folder must not need them
    work = tmp_path / "scenario"
    shutil.copytree(REPO / "config" / "maps", work / "maps")
    shutil.copy(REPO / "config" / "lab_map.yaml", work / "lab_map.yaml")
    out = tmp_path / "run"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(work / "lab_map.yaml"),
                           "--out", str(out), "--domain-id", str(ros_domain_id), "--no-plots", "--quiet",
                           "--disturbances", str(REPO / "config" / "disturbances" / "realistic.yaml")],
                          env=ros_env, cwd=tmp_path, capture_output=True, text=True, timeout=HANG_GUARD)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["all_reached"] and metrics["collisions"] == [], text
    scn = load_scenario(work / "lab_map.yaml")
    assert metrics["min_obstacle_clearance_m"] > 0.0  # the map's cells are the obstacles measured
    shutil.rmtree(work)
    # the run's scenario copy (with the disturbances) has the map copied beside it; the bag, the map written out
    copy = load_scenario(out / "scenario.yaml")
    assert copy.map_file == str((out / "map.yaml").resolve()), copy.map_file
    assert copy.obstacles == scn.obstacles and copy.workspace == scn.workspace
    again = read_run(out)
    assert again.scenario.obstacles == scn.obstacles
    assert again.counts.get("/map") == 1, again.counts  # the planner's latched /map, recorded as any topic
    # the report's figures draw the map from the bag's /map, with its blocks outlined, as the launcher's do
    assert again.scenario.map_from == scn.map_from and again.scenario.occupancy is not None
    assert (again.scenario.occupancy.values == scn.occupancy.values).all()
    assert again.scenario.occupancy.bounds == pytest.approx(scn.occupancy.bounds, abs=1e-6)  # (float32 resolution)
    remade = run_metrics(again)
    for key in ("all_reached", "collisions", "makespan_s", "sum_of_costs_s", "min_obstacle_clearance_m"):
        assert remade[key] == metrics[key], key
