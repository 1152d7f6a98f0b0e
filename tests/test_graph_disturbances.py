"""Whole graph under the realistic disturbance profile: the paper mission still reaches every goal, no contact."""
from __future__ import annotations

import csv
import json

import yaml

from mrnav_sim.sim.disturbances import load_disturbances
from mrnav_sim.model.scenario import load_scenario
from conftest import CONFIG
from test_graph import PAPER, _run_to_end

REALISTIC = CONFIG / "disturbances" / "realistic.yaml"


def test_paper_mission_under_the_realistic_profile(tmp_path, python_exe, ros_env, ros_domain_id):
    scenario = load_scenario(PAPER)
    code, run = _run_to_end(tmp_path, python_exe, ros_env, ros_domain_id, scenario.robot_names,
                            "--no-plots", "--disturbances", str(REALISTIC))
    assert code == 0, run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    profile = load_disturbances(str(REALISTIC))
    assert metrics["disturbances"] == profile.as_dict()
    # The scenario actually run is kept beside the results, with the profile as its section.
    assert load_scenario(run.out / "scenario.yaml").disturbances == profile
    assert yaml.safe_load(PAPER.read_text()).get("disturbances") is None  # the original is untouched
    assert metrics["all_reached"] and metrics["collisions"] == []
    tolerance = yaml.safe_load((CONFIG / "controller.yaml").read_text())["/**"]["ros__parameters"]["goal_tolerance"]
    for r in metrics["robots"]:
        assert r["reached_goal"] and r["final_position_error_m"] <= tolerance, r
        # The disturbances act: errors ten times the ideal robot's 0.01 cm and more (0.3 cm measured with the
        # step-ahead reference, 0.56 cm before it), still within the planner's margin.
        assert 0.001 < max(r["max_abs_error_x_m"], r["max_abs_error_y_m"]) < scenario.clearance, r
        assert r["max_odom_drift_m"] == 0.0  # the realistic profile keeps the odometry exact
        assert r["max_abs_wheel_speed_mps"] <= scenario.robot.max_wheel_speed
    assert metrics["min_obstacle_clearance_m"] > 0.0
    with open(run.out / "robot1.csv") as fh:
        header = next(csv.reader(fh))
    assert header[-3:] == ["x_odom", "y_odom", "yaw_odom"]


def test_open_loop_feedforward_fails_the_same_mission(tmp_path, python_exe, ros_env, ros_domain_id):
    """Only a feedback controller passes the test above: the same run with open-loop feedforward
    (the reference's own wheel speeds, no error feedback) slips and pulls off its path and fails."""
    scenario = load_scenario(PAPER)
    code, run = _run_to_end(tmp_path, python_exe, ros_env, ros_domain_id, scenario.robot_names,
                            "--no-plots", "--disturbances", str(REALISTIC),
                            "--controller", "feedforward")
    assert code == 1, run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    assert not metrics["all_reached"] or metrics["collisions"], metrics
    worst = max(max(r["max_abs_error_x_m"], r["max_abs_error_y_m"]) for r in metrics["robots"])
    assert worst > scenario.clearance, worst  # far past the margin the feedback controllers keep
