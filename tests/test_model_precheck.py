"""The launcher checks the controllers' model against the scenario before the plan (:meth:`Mission._model_problem`).

A scenario the shipped MERNN cannot drive (another sample time) was planned first and failed only when the
controllers started; the launcher now says so at once. No ROS: the check is the controllers' own model check.
"""
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

from mrnav_sim.launch.mission import Mission
from mrnav_sim.model.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]


def _mission(scenario, tmp_path, **args) -> Mission:
    ns = SimpleNamespace(**{"model": None, "controller": None, **args})
    return Mission(scenario, REPO / "config" / "paper_three_robots.yaml", tmp_path, REPO / "config", ns, None)


def test_the_model_is_checked_against_the_scenario_before_the_run(tmp_path):
    paper = load_scenario(REPO / "config" / "paper_three_robots.yaml")
    assert _mission(paper, tmp_path)._model_problem() is None  # the shipped model drives the paper's robots
    fast = replace(paper, sample_time=0.05)
    problem = _mission(fast, tmp_path)._model_problem()
    assert problem is not None and "trained for sample_time = 0.1 but the robot has 0.05" in problem
    # another controller needs no model; a corrupt --model is named
    assert _mission(fast, tmp_path, controller="kanayama")._model_problem() is None
    broken = tmp_path / "broken.json"
    broken.write_text("{", encoding="utf-8")
    assert "corrupt JSON" in _mission(paper, tmp_path, model=broken)._model_problem()
