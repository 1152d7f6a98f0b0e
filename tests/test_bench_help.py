"""Every benchmark command answers ``--help`` with its usage and exit 0, and runs nothing.

A newcomer asks a benchmark command for ``--help`` before starting a run of minutes; a script that ignored
the flag started its whole benchmark instead. Only the argument
parsing runs here (each benchmark's ``main`` parses its arguments before any work), so this is fast.
"""
from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO

# The benchmark commands the README and docs/benchmarks/ name (the other bench/ files are their helpers).
COMMANDS = ("sim_step.py", "tracking.py", "graph.py", "planning.py", "fleet.py", "fleet_speed.py",
            "fleet_same_plans.py", "kernel_replay.py", "lns_cost.py", "dds_floor.py", "split_datagrams.py",
            "bag_rows.py", "long_mission.py", "controller_step.py", "fleet_scenes.py", "map_blocks.py",
            "steady_speeds.py", "streamed_goals.py")


@pytest.mark.parametrize("script", COMMANDS)
def test_benchmark_help_prints_usage_and_runs_nothing(script):
    proc = subprocess.run([sys.executable, str(REPO / "bench" / script), "--help"], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage:"), proc.stdout[:300]
    assert "benchmark wall time" not in proc.stdout and "|---" not in proc.stdout


def test_fleet_scenes_writes_an_instance_as_a_scenario_file(tmp_path):
    """``bench/fleet_scenes.py --write NAME FILE``: the benchmark's instance as a scenario ``plan`` and ``bringup``
    read (the junction row of the fleet examples' table, docs/planning.md, had no file); an unknown name exits 2 with
    the names."""
    from mrnav_sim.model.scenario import load_scenario

    out = tmp_path / "j.yaml"
    script = str(REPO / "bench" / "fleet_scenes.py")
    proc = subprocess.run([sys.executable, script, "--write", "junction-8", str(out)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    scn = load_scenario(out)
    assert scn.name == "junction-8" and len(scn.robots) == 8
    bad = subprocess.run([sys.executable, script, "--write", "junction", str(out)], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "junction-4" in bad.stderr, bad.stderr


def test_the_swaps_are_fleets_whose_goals_are_other_robots_starts():
    """``bench/fleet.py --swaps``: every robot of every instance but the stay-at-home centre starts at another
    robot's goal (what the two phases are for), and the five-pair doorway and the T-junction are the shipped
    examples' fleets."""
    sys.path.insert(0, str(REPO / "bench"))
    try:
        import fleet_scenes
    finally:
        sys.path.remove(str(REPO / "bench"))
    from mrnav_sim.model.scenario import load_scenario, parse_scenario
    from mrnav_planner.fleet import step_aside

    for _family, doc in fleet_scenes.swaps():
        scn = parse_scenario(doc)
        reach = 2 * scn.robot.radius + scn.clearance + step_aside.REACH_EXTRA
        moving = [i for i, r in enumerate(scn.robots) if r.goal != r.start]
        assert step_aside.blocking_starts(scn, reach) == moving and len(moving) >= len(scn.robots) - 1, doc["name"]
        assert sorted(tuple(r.goal) for r in scn.robots) == sorted(tuple(r.start) for r in scn.robots), doc["name"]
    shipped = load_scenario(REPO / "config" / "doorway_swaps.yaml")
    door = parse_scenario(fleet_scenes.doorway(5))
    assert [(r.name, r.start, r.goal) for r in door.robots] == [(r.name, r.start, r.goal) for r in shipped.robots]
    assert door.obstacles == shipped.obstacles
    shipped = load_scenario(REPO / "config" / "tee_junction.yaml")
    tee = parse_scenario(fleet_scenes.tee_junction())
    assert [(r.name, r.start, r.goal) for r in tee.robots] == [(r.name, r.start, r.goal) for r in shipped.robots]
    assert tee.obstacles == shipped.obstacles


def test_map_blocks_instance_is_a_valid_map_scenario(tmp_path):
    """``bench/map_blocks.py``'s generated map loads as a scenario (every start and goal clear of it), and its
    blocks of 10 cm give far fewer rectangles than its cells."""
    sys.path.insert(0, str(REPO / "bench"))
    try:
        import map_blocks
    finally:
        sys.path.remove(str(REPO / "bench"))
    from mrnav_sim.model.scenario import load_scenario

    cells = load_scenario(map_blocks.write_case(tmp_path, 3, 0.0))
    blocks = load_scenario(map_blocks.write_case(tmp_path, 3, 0.1))
    assert cells.workspace == blocks.workspace and cells.workspace.size == (20.0, 15.0)
    assert len(blocks.obstacles) * 3 < len(cells.obstacles), (len(blocks.obstacles), len(cells.obstacles))


# A bad value is refused before anything runs, with the option named: before, these ran minutes of work (or all of
# it) and ended in a traceback, or ran anyway.
BAD_VALUES = [("graph.py", ["--modes", "foo", "--no-disturbances"], "--modes: 'foo' is none of"),
              ("graph.py", ["--grid", "-5", "--no-disturbances"], "--grid: -5 robots"),
              ("graph.py", ["--repeat", "0", "--no-disturbances"], "--repeat must be at least 1"),
              ("tracking.py", ["--random", "0"], "--random must be at least 1"),
              ("tracking.py", ["--out", "/nonexistent-mrnav/x.md"], "--out: no folder /nonexistent-mrnav"),
              ("tracking.py", ["--clean-model", "config/planner.yaml"], "cannot use MERNN model config/planner.yaml"),
              ("tracking.py", ["--paper-model", "README.md"], "cannot use MERNN model README.md"),
              ("fleet_speed.py", ["--repeat", "0"], "--repeat must be at least 1"),
              ("fleet_speed.py", ["--set", "nosuchkey=3"], "--set: no planner parameter 'nosuchkey'"),
              ("controller_step.py", ["--steps", "0"], "--steps must be at least 1"),
              ("kernel_replay.py", ["--rooms", "10"], "--rooms wants N:SEED, got '10'"),
              ("long_mission.py", ["--lanes", "0"], "--lanes must be at least 1"),
              ("long_mission.py", ["--scenario", "/nonexistent-mrnav.yaml"], "--scenario: no scenario file"),
              ("fleet_scenes.py", ["--write", "junction-4", "/nonexistent-mrnav/x.yaml"], "--write: no folder"),
              ("planning.py", ["--markdown", "/nonexistent-mrnav/x.md"], "--markdown: no folder"),
              ("fleet.py", ["--delays-up-to", "-5"], "--delays-up-to must be a robot count >= 0"),
              ("fleet.py", ["--more-rooms", "--swaps"], "give --more-rooms or --swaps, not both"),
              ("streamed_goals.py", ["--goals", "1"], "--goals must be at least 2")]


@pytest.mark.parametrize("script,args,message", BAD_VALUES, ids=[f"{s} {' '.join(a)}" for s, a, _ in BAD_VALUES])
def test_a_bad_value_is_refused_before_any_work(script, args, message):
    proc = subprocess.run([sys.executable, str(REPO / "bench" / script), *args], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and message in proc.stderr, proc.stdout[-500:] + proc.stderr[-1500:]
    assert "Traceback" not in proc.stderr and "|---" not in proc.stdout


def test_graph_writes_its_grid_map_as_a_scenario(tmp_path):
    from mrnav_sim.model.scenario import load_scenario

    out = tmp_path / "grid.yaml"
    proc = subprocess.run([sys.executable, str(REPO / "bench" / "graph.py"), "--write-grid", "12", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and f"wrote {out}" in proc.stdout, proc.stderr
    assert len(load_scenario(out).robots) == 12
    bad = subprocess.run([sys.executable, str(REPO / "bench" / "graph.py"), "--write-grid", "0", str(out)], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--write-grid: '0' robots" in bad.stderr
