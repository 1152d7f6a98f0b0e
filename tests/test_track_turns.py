"""The track command on a ``t,x,y,yaw`` reference: a plan's turns in place tracked as in the graph (no ROS).

The planned reference of ``config/turn_in_place.yaml`` turns on the spot at its start (the robot starts facing
away) and at its goal (a goal yaw). Written with its yaw column, ``track`` drives the robot through the very
commands of the controller node's session (:class:`TrackingSession`, the same in-place rotation law and
switch); written as ``t,x,y`` the turns are waits and the robot never faces the goal yaw.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from mrnav_sim.model.kinematics import wrap_angle
from mrnav_sim.model.scenario import load_scenario
from mrnav_planner.planner import plan
from mrnav_controller.control.controllers import make_controller
from mrnav_controller.control.session import TrackingSession, validate_plan
from mrnav_controller.evaluation.reference_csv import ReferenceError, read_reference, write_reference
from mrnav_controller.evaluation.track import main as track_main
from mrnav_controller.evaluation.tracking import simulate
from mrnav_controller.evaluation.turn_tracking import simulate_session

from conftest import CONFIG
from figcheck import assert_plot


@pytest.fixture(scope="module")
def turning():
    """(scenario, robot1's planned reference) of the turn-in-place example."""
    scn = load_scenario(CONFIG / "turn_in_place.yaml")
    return scn, plan(scn, seed=0).robots[0].reference


def test_a_yaw_column_is_read_back_and_checked(tmp_path, turning):
    _, ref = turning
    path = tmp_path / "ref.csv"
    write_reference(path, ref.xy, 0.1, ref.yaw)
    xy, dt, yaw = read_reference(path)
    assert dt == pytest.approx(0.1) and np.allclose(xy, ref.xy) and np.allclose(yaw, ref.yaw)
    write_reference(path, ref.xy, 0.1)
    assert read_reference(path)[2] is None
    path.write_text("t,x,y,yaw\n0,0,0,0\n0.1,0.1,0\n", encoding="utf-8")
    with pytest.raises(ReferenceError, match="line 3: expected 4 values t,x,y,yaw, got 3"):
        read_reference(path)


def test_track_drives_a_plans_turns_exactly_as_the_controller_node(turning):
    scn, ref = turning
    session = TrackingSession(scn.robot, scn.sample_time, make_controller("mernn", scn.robot,
                                                                          sample_time=scn.sample_time))
    graph = simulate_session(session, validate_plan("map", "map", ref.t, ref.xy, ref.yaw),
                             np.array([ref.x[0], ref.y[0], ref.yaw[0]]), scn.robot, scn.sample_time)
    run = simulate(ref.xy, scn.sample_time, scn.robot, make_controller("mernn", scn.robot,
                                                                       sample_time=scn.sample_time),
                   turn_yaw=ref.yaw)
    k = len(ref.t)
    assert np.allclose(run.poses, graph.poses[:k], atol=1e-9), "the same commands, step for step"
    assert run.poses[0, 2] == pytest.approx(ref.yaw[0]) and abs(wrap_angle(run.poses[-1, 2] - ref.yaw[-1])) < 0.05


def test_the_yaw_column_makes_the_robot_turn_where_the_plan_does(tmp_path, turning):
    scn, ref = turning
    results = {}
    for name, yaw in (("with", ref.yaw), ("without", None)):
        csv = tmp_path / f"{name}.csv"
        write_reference(csv, ref.xy, scn.sample_time, yaw)
        out, fig = tmp_path / f"{name}.json", tmp_path / "figures" / f"{name}.png"
        assert track_main(["--reference", str(csv), "--out", str(out), "--plot", str(fig)]) == 0
        assert_plot(fig)
        results[name] = json.loads(out.read_text())
        run = simulate(ref.xy, scn.sample_time, scn.robot, make_controller("mernn", scn.robot,
                                                                           sample_time=scn.sample_time),
                       turn_yaw=yaw)
        results[name]["end_yaw"] = float(run.poses[-1, 2])
    with_yaw, without = results["with"], results["without"]
    assert with_yaw["max_abs_error_yaw_rad"] < 0.05 and with_yaw["final_position_error_m"] < 0.01
    assert abs(wrap_angle(with_yaw["end_yaw"] - ref.yaw[-1])) < 0.05
    assert abs(wrap_angle(without["end_yaw"] - ref.yaw[-1])) > 0.5, "without the column it never turns to the goal yaw"


def test_with_the_yaw_column_the_yaw_error_is_taken_against_it_as_the_graph_takes_it(tmp_path):
    """Kanayama lands exactly on the paper plan's samples, so its chord headings are the only yaw difference: the
    column's tangent headings differ from them on the tight arcs (docs/paper.md, Differences from the paper: Yaw
    error)."""
    scn = load_scenario(CONFIG / "paper_three_robots.yaml")
    ref = plan(scn, seed=0).robots[0].reference
    got = {}
    for name, yaw in (("with", ref.yaw), ("without", None)):
        csv, out = tmp_path / f"{name}.csv", tmp_path / f"{name}.json"
        write_reference(csv, ref.xy, scn.sample_time, yaw)
        assert track_main(["--reference", str(csv), "--out", str(out), "--controller", "kanayama"]) == 0
        got[name] = json.loads(out.read_text())
    chord = np.arctan2(np.diff(ref.y), np.diff(ref.x))
    moving = np.hypot(np.diff(ref.x), np.diff(ref.y)) > 1e-9
    tangent_off = float(np.max(np.abs(wrap_angle(ref.yaw[1:][moving] - chord[moving]))))
    assert got["without"]["max_abs_error_yaw_rad"] < 1e-6 and got["with"]["max_abs_error_x_m"] < 1e-6
    assert got["with"]["max_abs_error_yaw_rad"] == pytest.approx(tangent_off, abs=1e-6) and tangent_off > 0.02
