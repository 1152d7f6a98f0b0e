"""The plan command: exit codes 0 / 2 / 3, messages, and the JSON layout."""
from __future__ import annotations

import copy
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from mrnav_planner.plan import main
from figcheck import assert_plot

DATA = Path(__file__).parent / "data" / "planner"
CONFIG = Path(__file__).resolve().parents[1] / "config"

BASE = {
    "name": "cmd-test",
    "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 5.0, "ymax": 5.0},
    "sample_time": 0.1,
    "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0},
    "clearance": 0.05,
    "nominal_speed": 0.15,
    "obstacles": [{"type": "circle", "center": [2.5, 2.5], "radius": 0.5}],
    "robots": [{"name": "robot1", "start": [0.5, 0.5], "goal": [4.5, 4.5]},
               {"name": "robot2", "start": [0.5, 4.5], "goal": [4.5, 0.5]}],
}


def _edit(fn):
    doc = copy.deepcopy(BASE)
    fn(doc)
    return yaml.safe_dump(doc)


INVALID = {
    "unknown key": (_edit(lambda d: d.update(colour="red")), "unknown key 'colour'"),
    "wrong type": (_edit(lambda d: d.update(sample_time="fast")), "sample_time: must be a finite number"),
    "non-positive size": (_edit(lambda d: d["obstacles"].append({"type": "circle", "center": [1, 3], "radius": 0})),
                          "radius: must be > 0"),
    "non-positive workspace": (_edit(lambda d: d["workspace"].update(xmax=0.0)), "non-positive size"),
    "non-positive sample time": (_edit(lambda d: d.update(sample_time=0.0)), "sample_time: must be > 0"),
    "start outside": (_edit(lambda d: d["robots"][0].update(start=[-1.0, 0.5])), "outside the workspace"),
    "goal in obstacle": (_edit(lambda d: d["robots"][0].update(goal=[2.5, 2.5])), "inside obstacles["),
    "start too close to obstacle": (_edit(lambda d: d["robots"][0].update(start=[2.5, 1.85])),
                                    "from obstacles[0] (a circle), closer than radius + clearance"),
    "start too close to wall": (_edit(lambda d: d["robots"][0].update(start=[0.1, 0.5])), "from a wall"),
    "robots too close": (_edit(lambda d: d["robots"][1].update(start=[0.6, 0.6])), "closer than two radii + clearance"),
    "duplicate names": (_edit(lambda d: d["robots"][1].update(name="robot1")), "duplicate robot name 'robot1'"),
    "malformed YAML": ("name: [unclosed\nworkspace: {", "malformed YAML"),
    "empty file": ("", "the file is empty"),
}


@pytest.mark.parametrize("case", sorted(INVALID))
def test_invalid_scenario_exits_2_with_its_message(case, tmp_path, capsys):
    text, message = INVALID[case]
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    out = tmp_path / "paths.json"
    assert main(["--scenario", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not out.exists(), "nothing is written for an invalid scenario"


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["--scenario", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o.json")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_enclosed_goal_exits_3_naming_the_robot(tmp_path, capsys):
    out = tmp_path / "paths.json"
    assert main(["--scenario", str(DATA / "enclosed_goal.yaml"), "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert "robot1" in err and "enclosed" in err
    assert not out.exists()
    new, keep = tmp_path / "new", tmp_path / "kept"
    (keep / "old").mkdir(parents=True)
    argv = ["--scenario", str(DATA / "enclosed_goal.yaml"), "--out", str(new / "a" / "p.json"),
            "--plot", str(keep / "b" / "plot.png")]
    assert main(argv) == 3
    assert not new.exists(), "the --out folder it made is gone: no plan written"
    # the figure asked for shows the failure: the robots without a path named, no path drawn (they have none)
    assert sorted(p.name for p in keep.iterdir()) == ["b", "old"]
    assert (keep / "b" / "plot.png").read_bytes()[:4] == b"\x89PNG"
    from mrnav_sim.model.scenario import load_scenario
    from mrnav_planner.planner import PlanningError, plan

    with pytest.raises(PlanningError) as info:
        plan(load_scenario(DATA / "enclosed_goal.yaml"))
    assert info.value.paths is None and info.value.place is None and info.value.blocker is None
    two = tmp_path / "two.yaml"  # a second robot whose goal is enclosed too: named with it
    two.write_text((DATA / "enclosed_goal.yaml").read_text()
                   + "  - {name: robot2, start: [1.0, 4.0], goal: [2.95, 3.55]}\n")
    with pytest.raises(PlanningError) as info:
        plan(load_scenario(two))
    assert (info.value.robot, info.value.also) == ("robot1", ("robot2",))


def test_success_writes_the_json_layout_and_a_plot(tmp_path):
    out = tmp_path / "paths.json"
    fig = tmp_path / "fig.png"
    assert main(["--scenario", str(CONFIG / "paper_three_robots.yaml"), "--out", str(out), "--seed", "4",
                 "--plot", str(fig)]) == 0
    doc = json.loads(out.read_text())
    assert doc["scenario"] == "paper-three-robots" and doc["seed"] == 4
    assert [r["name"] for r in doc["robots"]] == ["robot1", "robot2", "robot3"]
    for r in doc["robots"]:
        for key in ("name", "length_m", "planning_time_s", "start_delay_s", "waypoints", "reference",
                    "qo_waypoints", "cost_history", "iterations"):
            assert key in r
        ref = r["reference"]
        assert set(ref) == {"t", "x", "y", "yaw"}
        assert len({len(ref[k]) for k in ref}) == 1
        assert len(r["cost_history"]) == r["iterations"] + 1
        assert all(len(p) == 2 for p in r["waypoints"] + r["qo_waypoints"])
    assert_plot(fig, min_width=900)


def test_the_pso_corner_fallback_is_kept_in_the_json_but_not_printed(tmp_path, capsys):
    """Most robots of a map with obstacles printed "PSO global best cuts an obstacle corner: best collision-free
    particle used", an internal fallback a user cannot act on: the JSON keeps it, the console line leaves it out."""
    from mrnav_planner.path.solo import PSO_CORNER_NOTE, shown_notes

    assert shown_notes([PSO_CORNER_NOTE, "waits 2 s"]) == ["waits 2 s"]
    out = tmp_path / "paths.json"
    assert main(["--scenario", str(CONFIG / "paper_three_robots.yaml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    kept = [r["name"] for r in json.loads(out.read_text())["robots"] if PSO_CORNER_NOTE in r["notes"]]
    assert kept, "the paper mission's plan has the fallback for some robot (else this test shows nothing)"
    assert "cuts an obstacle corner" not in printed and all(f"{n}: " in printed for n in kept), printed


def test_module_entry_point_exit_codes(tmp_path, python_exe):
    """The real ``python -m mrnav_planner.plan`` process returns the documented codes."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("")
    runs = [(bad, 2), (DATA / "enclosed_goal.yaml", 3), (DATA / "crossing.yaml", 0)]
    for scenario, code in runs:
        proc = subprocess.run([python_exe, "-m", "mrnav_planner.plan", "--scenario", str(scenario),
                               "--out", str(tmp_path / "o.json")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == code, (scenario, proc.stdout, proc.stderr)
        assert "Traceback" not in proc.stderr


def test_start_on_another_robots_goal_is_planned(tmp_path, capsys):
    # A start on another robot's goal used to be refused (exit 2); it is an ordinary queue now.
    text = _edit(lambda d: d["robots"][1].update(start=[4.5, 4.45], goal=[0.5, 2.5]))  # on robot1's goal
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    assert main(["--scenario", str(path), "--out", str(tmp_path / "o.json")]) == 0
    robots = json.loads((tmp_path / "o.json").read_text())["robots"]
    r1, r2 = (np.column_stack([r["reference"]["x"], r["reference"]["y"]]) for r in robots)
    t1, t2 = (np.asarray(r["reference"]["t"]) for r in robots)
    # robot2 has left robot1's goal before robot1 arrives there
    left = t2[np.argmax(np.hypot(*(r2 - r2[0]).T) > 0.35)]
    assert left < t1[-1]


def test_params_file_sets_planner_parameters_and_bad_ones_exit_2(tmp_path, capsys):
    # config/planner.yaml (a ROS 2 parameters file) gives the defaults' plan; a plain mapping sets what it names
    # (the paper's polynomial references: refused where they would cut the clearance, as the notes say)
    scenario = str(CONFIG / "paper_three_robots.yaml")
    assert main(["--scenario", scenario, "--out", str(tmp_path / "default.json")]) == 0
    assert main(["--scenario", scenario, "--out", str(tmp_path / "node.json"),
                 "--params", str(CONFIG / "planner.yaml")]) == 0
    default, node = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("default", "node"))
    assert [r["reference"] for r in default["robots"]] == [r["reference"] for r in node["robots"]]
    poly = tmp_path / "poly.yaml"
    poly.write_text("smoothing: polynomial\n")
    assert main(["--scenario", scenario, "--out", str(tmp_path / "poly.json"), "--params", str(poly)]) == 0
    notes = [n for r in json.loads((tmp_path / "poly.json").read_text())["robots"] for n in r["notes"]]
    assert any("polynomial" in n for n in notes)
    capsys.readouterr()
    for text, message in (("smoothin: polynomial\n", "unknown planner parameter(s) smoothin"),
                          ("smoothing: wavy\n", "parameter 'smoothing' must be one of"),
                          ("[1, 2]\n", "a mapping of planner parameters expected"),
                          ("turn_threshold: 30\n", "degrees given for radians?"),
                          ("step_aside: maybe\n", "parameter 'step_aside' must be true or false, got 'maybe'"),
                          ('step_aside: "false"\n', "parameter 'step_aside' must be true or false, got 'false'"),
                          ("ramp_time: 1.0\nramp_time: 2.0\n", "key 'ramp_time' given twice (lines 1 and 2)"),
                          ("polynomial_degree: 500\n", "'polynomial_degree' must be at most 30, got 500")):
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(SystemExit) as exc:
            main(["--scenario", scenario, "--out", str(tmp_path / "x.json"), "--params", str(bad)])
        assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_a_ros2_params_files_sections_merge_as_the_node_reads_them(tmp_path):
    """'/**' and 'planner_node' both apply (the node's own section wins); another node's section is not the planner's;
    --solo-workers overrides the file only when given."""
    from mrnav_planner.plan import planner_config

    both = tmp_path / "both.yaml"
    both.write_text("/**:\n  ros__parameters: {ramp_time: 2.0, pso_particles: 20}\n"
                    "planner_node:\n  ros__parameters: {pso_max_iterations: 2, pso_particles: 10}\n"
                    "sim_node:\n  ros__parameters: {realtime: true}\n")
    cfg = planner_config(str(both))
    assert (cfg.ramp_time, cfg.pso_max_iterations, cfg.pso_particles) == (2.0, 2, 10)
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters: {ramp_time: 2.0}\nplanner_node:\n  ros__parameters: {pso_particles: -5}\n")
    with pytest.raises(ValueError, match="pso_particles"):
        planner_config(str(bad))
    other = tmp_path / "other.yaml"
    other.write_text("sim_node:\n  ros__parameters: {realtime: true}\n")
    with pytest.raises(ValueError, match="no section for the planner node"):
        planner_config(str(other))
    word = tmp_path / "word.yaml"
    word.write_text("pso_particles: thirty\n")
    with pytest.raises(ValueError, match="'pso_particles' must be an integer, got 'thirty'"):
        planner_config(str(word))
    assert planner_config(str(CONFIG / "planner.yaml")).solo_workers == 1  # the file's (config/planner.yaml)
    assert planner_config(str(CONFIG / "planner.yaml"), 3).solo_workers == 3


def test_two_outputs_in_one_file_are_refused(tmp_path, capsys):
    scenario = str(CONFIG / "paper_three_robots.yaml")
    # (--out and --plot in one file: --out named like a figure, refused before; see test_out_named_like_a_figure)
    for out, extra, says in ((tmp_path / "same.png", ["--plot", str(tmp_path / "same.png")], "written as JSON"),
                             (tmp_path / "p.json", ["--plot", str(tmp_path / "f.png"), "--fleet-plot",
                                                    str(tmp_path / "f.png")], "name the same file")):
        with pytest.raises(SystemExit) as exc:
            main(["--scenario", scenario, "--out", str(out), *extra])
        assert exc.value.code == 2 and says in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_an_output_that_is_an_input_is_refused(tmp_path, capsys):
    """``--out`` (or a figure) naming the scenario or the --params file would overwrite what the command read."""
    scenario = tmp_path / "my.yaml"
    scenario.write_text((CONFIG / "swap_two_robots.yaml").read_text())
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters: {ramp_time: 2.0}\n")
    before = scenario.read_text(), params.read_text()
    for flag, out in (("--out", scenario), ("--plot", params), ("--fleet-plot", scenario)):
        argv = ["--scenario", str(scenario), "--params", str(params), "--out", str(tmp_path / "p.json")]
        argv = [*argv, flag, str(out)] if flag != "--out" else [*argv[:-1], str(out)]
        with pytest.raises(SystemExit) as exc:
            main(argv)
        err = capsys.readouterr().err
        assert exc.value.code == 2 and f"{flag} {out} is the " in err and "file: it would be overwritten" in err, err
    assert (scenario.read_text(), params.read_text()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.yaml", "params.yaml"]


def test_an_output_on_the_scenarios_map_files_or_a_hard_link_to_an_input_is_refused(tmp_path, capsys):
    """The map YAML and image a scenario reads are inputs too (``--out`` there replaced the map with plan JSON), and
    a hard link to an input is that input (compared by device and inode, not by name)."""
    import shutil

    for name in ("lab.yaml", "lab.pgm"):
        shutil.copy(CONFIG / "maps" / name, tmp_path / name)
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: m\nmap: lab.yaml\nrobots:\n  - {name: robot1, start: [0.5, 0.5], goal: [5.5, 3.5]}\n")
    os.link(scenario, tmp_path / "link.json")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    for out, what in (("lab.yaml", "the scenario's map file"), ("lab.pgm", "the scenario's map image file"),
                      ("link.json", "the --scenario file")):
        with pytest.raises(SystemExit) as exc:
            main([str(scenario), "--out", str(tmp_path / out)])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and f"--out {tmp_path / out} is {what}: it would be overwritten" in err, err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_out_paths_that_are_not_file_names_are_refused(tmp_path, capsys, monkeypatch):
    """``-`` wrote a file named '-' (not standard output), ``dir/`` a file named ``dir``, and an empty name was
    called a directory."""
    monkeypatch.chdir(tmp_path)
    scenario = str(CONFIG / "swap_two_robots.yaml")
    for out, said in (("-", "'-' is not standard output here; give a file name"),
                      (str(tmp_path / "new") + "/", "ends with '/', a folder; give a file name"),
                      ("", "is empty; give a file name")):
        with pytest.raises(SystemExit) as exc:
            main([scenario, "--out", out])
        assert exc.value.code == 2 and said in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_the_command_prints_the_fleet_line_notes_and_files(tmp_path, capsys):
    """After the robots' lines: the planned makespan and sum of arrivals (the references' ends, as in the JSON) and
    the planning time, the fleet's notes and the files written."""
    out, fig = tmp_path / "p.json", tmp_path / "f.png"
    assert main(["--scenario", str(CONFIG / "swap_two_robots.yaml"), "--out", str(out), "--fleet-plot", str(fig)]) == 0
    lines = capsys.readouterr().out.splitlines()
    doc = json.loads(out.read_text())
    ends = [r["reference"]["t"][-1] for r in doc["robots"]]
    fleet = next(ln for ln in lines if ln.startswith("fleet: "))
    assert f"planned makespan {max(ends):.1f} s" in fleet and f"sum of arrivals {sum(ends):.1f} s" in fleet, fleet
    # the time the plan took: the robots' planning times, which share the coordination out, added up
    assert f"planned in {sum(r['planning_time_s'] for r in doc['robots']):.2f} s" in fleet, fleet
    assert [ln[len("note: "):] for ln in lines if ln.startswith("note: ")] == doc["notes"]
    assert lines[-1] == f"wrote {out}, {fig}" and fig.is_file()


def test_every_bad_planner_parameter_is_named_at_once(tmp_path):
    from mrnav_planner.plan import planner_config

    bad = tmp_path / "bad.yaml"
    bad.write_text("turn_treshold: 1\nsmoothing: polynom\nmax_acceleration: -1\n")
    with pytest.raises(ValueError) as info:
        planner_config(str(bad))
    text = str(info.value)
    assert str(bad) in text and "turn_treshold" in text and "'smoothing'" in text and "'max_acceleration'" in text


def test_the_scenario_may_be_the_first_argument(tmp_path, capsys):
    """``plan config/x.yaml --out p.json`` reads as ``--scenario``; none, or two different ones, is a usage error."""
    scenario = str(CONFIG / "swap_two_robots.yaml")
    out = tmp_path / "p.json"
    assert main([scenario, "--out", str(out)]) == 0
    assert json.loads(out.read_text())["scenario"] == "swap-two-robots"
    assert main([scenario, "--scenario", scenario, "--out", str(tmp_path / "q.json")]) == 0  # the same file twice
    # the same file spelled two ways (a relative path through '..', a link to it)
    link = tmp_path / "link.yaml"
    link.symlink_to(scenario)
    other = os.path.relpath(str(CONFIG / ".." / "config" / "swap_two_robots.yaml"))
    assert main([str(link), "--scenario", other, "--out", str(tmp_path / "q2.json")]) == 0
    for argv, says in (([scenario, "--scenario", str(CONFIG / "dense_room.yaml")], "two scenarios given"),
                       ([], "a scenario YAML file is needed")):
        with pytest.raises(SystemExit) as exc:
            main(argv + ["--out", str(tmp_path / "r.json")])
        assert exc.value.code == 2 and says in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()


def test_a_fleet_out_of_coordination_time_says_so(tmp_path, capsys):
    """``coordination_time_limit`` reached: exit 3 saying the fleet had no plan in time, not that a robot has no
    path (its path exists; the coordination stopped)."""
    params = tmp_path / "p.yaml"
    params.write_text("coordination_time_limit: 1.0e-9\n")
    out = tmp_path / "o.json"
    argv = [str(CONFIG / "swap_two_robots.yaml"), "--out", str(out), "--params", str(params)]
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "error: no fleet plan within coordination_time_limit: gave up after 1e-09 s of coordination" in err, err
    assert "no path for robot" not in err and not out.exists()


def test_progress_lines_carry_the_time_since_the_start_and_the_stage():
    """Long work reports about once a second; each line starts with the seconds since planning began (one clock for
    every stage, never going back) and says which stage runs (a priority order, the search, the last pass, ...)."""
    import re

    from mrnav_sim.model.scenario import load_scenario
    from mrnav_planner.planner import plan

    lines = []
    plan(load_scenario(CONFIG / "dense_room.yaml"), progress=lines.append)  # about 5 s
    assert lines, "no progress on a plan of several seconds"
    times = []
    for line in lines:
        m = re.match(r"\[(\d+\.\d) s\] (.+)$", line)
        assert m, line
        times.append(float(m.group(1)))
        assert re.match(r"(solo paths|the first priority order|the second priority order|more priority orders|"
                        r"the fleet alternative|neighbourhood search|last pass|attempt \d+ of the fleet plan|no attempt places)",
                        m.group(2)), line
    assert times == sorted(times) and times[-1] >= 1.0


def test_out_named_like_a_figure_is_refused(tmp_path, capsys):
    """``--out x.png`` would write the plan's JSON into a file named as a figure: a usage error, nothing written."""
    with pytest.raises(SystemExit) as exc:
        main([str(CONFIG / "swap_two_robots.yaml"), "--out", str(tmp_path / "paths.png")])
    assert exc.value.code == 2 and "the plan is written as JSON" in capsys.readouterr().err
    assert not (tmp_path / "paths.png").exists()


def test_the_shipped_scene_without_a_solution_exits_3_and_draws_where(tmp_path, capsys):
    """``config/corridor_too_narrow.yaml``: two robots swap ends of a corridor one robot wide, no bay, no room at
    its ends. Exit 3 naming both and the narrow way; both figures asked for show the failure; no plan written."""
    out, plot, fleet = tmp_path / "p.json", tmp_path / "plot.png", tmp_path / "fleet.svg"
    argv = [str(CONFIG / "corridor_too_narrow.yaml"), "--out", str(out), "--plot", str(plot),
            "--fleet-plot", str(fleet)]
    assert main(argv) == 3
    said = capsys.readouterr()
    assert "robot1" in said.err and "robot2" in said.err and "too narrow to pass" in said.err, said.err
    assert not out.exists() and plot.read_bytes()[:4] == b"\x89PNG" and b"<svg" in fleet.read_bytes()[:400]
    assert f"wrote {plot}, {fleet} (where the plan failed)" in said.out
    assert "earlier file" not in said.err
    out.write_text("an earlier plan")  # (a script reading it after exit 3 would take it for this one: said so)
    assert main(argv) == 3
    assert f"note: {out} is an earlier file, left as it was: no plan was written" in capsys.readouterr().err
    assert out.read_text() == "an earlier plan"


def test_a_figure_alone_needs_no_out_and_nothing_to_write_is_refused(tmp_path, capsys):
    fig = tmp_path / "only.png"
    assert main([str(CONFIG / "swap_two_robots.yaml"), "--fleet-plot", str(fig)]) == 0
    said = capsys.readouterr().out
    assert fig.read_bytes()[:4] == b"\x89PNG" and f"wrote {fig}\n" in said, said
    assert sorted(p.name for p in tmp_path.iterdir()) == ["only.png"], "no plan JSON written"
    with pytest.raises(SystemExit) as exc:
        main([str(CONFIG / "swap_two_robots.yaml")])
    assert exc.value.code == 2 and "nothing to write: give --out FILE.json" in capsys.readouterr().err


def test_a_start_within_the_planners_margin_says_so(tmp_path, capsys):
    """The scenario's check keeps radius + clearance from the walls; the planner 2 mm more (``margin``). A start
    between the two passed the check and then exited 3 as 'enclosed: no free quarter-orbit cell near it'."""
    doc = yaml.safe_load((CONFIG / "swap_two_robots.yaml").read_text())
    reach = doc["robot"]["radius"] + doc["clearance"]
    y = doc["robots"][0]["start"][1]
    doc["robots"] = [{"name": "robot1", "start": [doc["workspace"]["xmin"] + reach + 0.001, y],
                      "goal": doc["robots"][0]["goal"]}]
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    assert main([str(scenario), "--out", str(tmp_path / "o.json")]) == 3
    err = capsys.readouterr().err
    assert "the start (" in err and "lies within the planner's safety distance of an obstacle or wall" in err, err
    assert "enclosed" not in err


def test_a_start_near_a_large_circle_is_told_how_the_circle_is_grown(tmp_path, capsys):
    """A circle is modelled as a polygon round it: towards its corners it reaches up to 0.48 % of the grown radius
    beyond it (18 mm for a circle of 3.5 m). A start 15 mm outside radius + clearance towards a corner was refused
    under a message that spoke of a 2 mm margin only; the message now says how circles are grown (a fuzz trial)."""
    import math

    reach = 0.15 + 0.05
    angle = math.pi / 32  # towards a corner of the 32-gon (its edges' middles are at 0, 2 pi / 32, ...)
    start = [5.0 + (3.5 + reach + 0.015) * math.cos(angle), 5.0 + (3.5 + reach + 0.015) * math.sin(angle)]
    doc = {"name": "big_circle", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 10.0},
           "obstacles": [{"type": "circle", "center": [5.0, 5.0], "radius": 3.5}],
           "robots": [{"name": "a", "start": start, "goal": [9.5, 9.5]}]}
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    assert main([str(scenario), "--out", str(tmp_path / "o.json")]) == 3
    err = capsys.readouterr().err
    assert "lies within the planner's safety distance" in err and "'polygon_sides'" in err, err
    doc["robots"][0]["start"] = [5.0 + 3.5 + reach + 0.015, 5.0]  # the same 15 mm towards an edge's middle: planned
    scenario.write_text(yaml.safe_dump(doc))
    assert main([str(scenario), "--out", str(tmp_path / "o.json")]) == 0
