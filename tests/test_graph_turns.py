"""Whole graph: robots started facing away from their paths turn in place first, stay on their paths and end
at their goal yaw (config/turn_in_place.yaml), on a private ROS domain, observed through the real topics."""
from __future__ import annotations

import csv
import json

import numpy as np

from mrnav_sim.model.kinematics import wrap_angle
from mrnav_sim.model.scenario import load_scenario
from mrnav_sim.model.turn_errors import turn_in_place_steps
from mrnav_sim.ros.ros_conversions import path_arrays
from mrnav_controller.evaluation.turn_tracking import path_deviation

from conftest import CONFIG
from rosutil import spin_until
from test_graph import HANG_GUARD, _start_observed, _teardown

TURNS = CONFIG / "turn_in_place.yaml"
OBSERVE_AT = 0.1  # [s] the run pauses here until the observer has the plans


def _csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_robots_started_facing_away_turn_in_place_stay_on_their_paths_and_end_at_their_goal_yaw(
        tmp_path, python_exe, ros_env, ros_domain_id):
    scn = load_scenario(TURNS)
    robots = scn.robot_names
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, robots, "--no-plots",
                                        "--no-bag", "--scenario", str(TURNS), "--pause-at", str(OBSERVE_AT))
    try:
        spin_until(ex, lambda: len(obs.plans) == len(robots) or run.proc.poll() is not None, HANG_GUARD, "the plans")
        spin_until(ex, lambda: obs.paused_at(OBSERVE_AT) or run.proc.poll() is not None, 60, "the pause")
        if run.proc.poll() is None:
            obs.resume(ex)
        code = run.wait(ex)
        plans = dict(obs.plans)
    finally:
        _teardown(ctx, obs, ex, run)
    assert code == 0, run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    assert metrics["collisions"] == []
    for task, r in zip(scn.robots, metrics["robots"]):
        # the published Path carries the turns: poses at the start (goal) position whose orientation changes
        frame, stamps, xy, yaw = path_arrays(plans[task.name])
        turning = turn_in_place_steps(np.column_stack([xy, yaw]))
        assert frame == "map" and turning[0] and turning[-1]
        assert abs(float(wrap_angle(yaw[0] - task.start_yaw))) < 1e-6
        assert abs(float(wrap_angle(yaw[-1] - task.goal_yaw))) < 1e-6
        # the robot stays within 2 cm of its path (and of its timed reference) and ends at its goal yaw
        log = _csv(run.out / f"{task.name}.csv")
        deviation = path_deviation(np.column_stack([log["x"], log["y"]]), xy)
        assert r["reached_goal"] and float(np.max(deviation)) < 0.02, (task.name, float(np.max(deviation)))
        assert max(r["max_abs_error_x_m"], r["max_abs_error_y_m"]) < 0.02
        assert abs(r["final_yaw_error_rad"]) <= 0.02
        assert abs(float(wrap_angle(log["yaw"][-1] - task.goal_yaw))) <= 0.02
        # it turned on the spot first: facing along its path before it left its start
        moved = np.flatnonzero(np.hypot(log["x"] - task.start[0], log["y"] - task.start[1]) > 0.005)[0]
        k = int(np.argmin(turning))
        path_direction = float(np.arctan2(xy[k + 1, 1] - xy[k, 1], xy[k + 1, 0] - xy[k, 0]))
        assert abs(float(wrap_angle(log["yaw"][moved] - path_direction))) < 0.1
        assert r["turn_max_position_error_m"] < 0.005 and r["turn_end_max_abs_yaw_error_rad"] < 0.02
