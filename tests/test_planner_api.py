"""The planner as a library: ``mrnav_planner.planner.plan`` refuses what is not a scenario, seed or config with a
TypeError that says what to pass; a plan says its makespan, sum of costs and planning time (the figures the ``plan``
command prints, also in its JSON) and every robot's position at any time, start delays and parking included.

A researcher's trial found the figures only on the console, ``plan(dict)`` failing with an AttributeError deep in
the planner, and numpy arrays refused as a scenario's points."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import REPO
from mrnav_planner.config import PlannerConfig
from mrnav_planner.planner import plan
from mrnav_planner.plan import main as plan_main
from mrnav_planner.report import plan_to_dict
from mrnav_sim.model.scenario import load_scenario, parse_scenario


@pytest.fixture(scope="module")
def swap():
    scn = load_scenario(REPO / "config" / "swap_two_robots.yaml")
    return scn, plan(scn, config=PlannerConfig(search_workers=1, solo_workers=1))


def test_a_plan_says_its_figures_and_positions(swap):
    scn, p = swap
    ends = [float(r.reference.t[-1]) for r in p.robots]
    assert p.makespan_s == max(ends) and p.sum_of_costs_s == pytest.approx(sum(ends))
    assert p.planning_time_s == pytest.approx(sum(r.planning_time_s for r in p.robots)) and p.planning_time_s > 0
    times = np.linspace(0.0, p.makespan_s + 5.0, 400)
    at = p.positions(times)
    assert at.shape == (len(p.robots), len(times), 2)
    for i, (r, robot) in enumerate(zip(p.robots, scn.robots)):
        assert np.allclose(at[i, 0], robot.start[:2], atol=1e-9)  # at its start at t = 0 (before any delay ends)
        assert np.allclose(at[i, -1], robot.goal[:2], atol=1e-9)  # parked at its goal after its reference
        on = p.positions(r.reference.t)[i]  # at the reference's own samples: the samples themselves
        assert np.allclose(on, r.reference.xy)
    doc = plan_to_dict(p)
    assert (doc["makespan_s"], doc["sum_of_costs_s"]) == (round(p.makespan_s, 6), round(p.sum_of_costs_s, 6))
    assert doc["planning_time_s"] == round(p.planning_time_s, 6)


def test_the_plan_command_writes_the_figures_it_prints(tmp_path, capsys):
    out = tmp_path / "p.json"
    assert plan_main(["--scenario", str(REPO / "config" / "swap_two_robots.yaml"), "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    printed = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("fleet: planned makespan"))
    assert f"makespan {doc['makespan_s']:.1f} s" in printed and f"sum of arrivals {doc['sum_of_costs_s']:.1f} s" in printed
    assert doc["makespan_s"] == max(r["reference"]["t"][-1] for r in doc["robots"])


@pytest.mark.parametrize("scenario,seed,config,message", [
    ({"robots": []}, 0, None, "plan() wants a Scenario, got dict (read it first: mrnav_sim.model.scenario"),
    ("config/swap_two_robots.yaml", 0, None, "plan() wants a Scenario, got str (read it first"),
    (None, "x", None, "plan() wants an integer seed >= 0, got 'x'"),
    (None, 1.5, None, "plan() wants an integer seed >= 0, got 1.5"),
    (None, 0, {"margin": 0.01}, "plan() wants a PlannerConfig for config, got dict (PlannerConfig(**mapping)"),
])
def test_plan_refuses_what_it_cannot_plan_with_a_type_error_saying_what_to_pass(swap, scenario, seed, config, message):
    with pytest.raises(TypeError) as err:
        plan(swap[0] if scenario is None else scenario, seed=seed, config=config)
    assert message in str(err.value)


def test_a_scenario_built_in_python_may_give_its_points_as_numpy_arrays():
    doc = {"name": "numpy-points", "workspace": {"xmin": 0, "ymin": 0, "xmax": 4, "ymax": 3},
           "robots": [{"name": "a", "start": np.array([0.5, 1.5]), "goal": np.array([3.5, 1.5, 0.0])}],
           "obstacles": [{"type": "circle", "center": np.array([2.0, 0.4]), "radius": 0.2}]}
    scn = parse_scenario(doc)
    assert scn.robots[0].start[:2] == (0.5, 1.5) and scn.robots[0].goal[:2] == (3.5, 1.5)
    with pytest.raises(ValueError, match=r"must be a list \[x, y\] or \[x, y, yaw\]"):
        parse_scenario({**doc, "robots": [{**doc["robots"][0], "start": np.zeros((2, 2))}]})


def test_a_start_just_under_a_millimetre_from_its_goal_is_said_under_it():
    """The note read "start 1 mm from the goal (under 1 mm)" for 0.9996 mm: as many digits as show it under."""
    doc = {"name": "nearly-there", "workspace": {"xmin": 0, "ymin": 0, "xmax": 4, "ymax": 3},
           "robots": [{"name": "a", "start": [1.0, 1.5], "goal": [1.0 + 0.9996e-3, 1.5]}]}
    notes = plan(parse_scenario(doc)).robots[0].notes
    assert any(n.startswith("start 0.9996 mm from the goal (under 1 mm)") for n in notes), notes
