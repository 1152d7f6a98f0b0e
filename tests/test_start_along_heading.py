"""A robot a little off its path's first direction (under ``turn_threshold``) leaves along its heading.

Before, its reference's heading stepped to the path's at the first sample and the controller closed the step from
rest: 0.2 m/s on one wheel in one step through the whole graph (0.41 rad off), four times the planner's own
``max_wheel_acceleration`` x T. The reference now starts along the robot's heading and bends onto the path
(:func:`mrnav_planner.path.solo.timed_reference`); where that bend would not keep the clearance, the path's own
spline is used as before.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.kinematics import wrap_angle
from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.path.solo import LEAVES_ALONG_NOTE
from mrnav_planner.planner import plan
from mrnav_controller.control.controllers import make_controller
from mrnav_controller.control.session import TrackingSession, validate_plan
from mrnav_controller.evaluation.turn_tracking import simulate_session


def _scenario(start, goal, ymax=4.0):
    return parse_scenario({"name": "bend", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 6.0, "ymax": ymax},
                           "robots": [{"name": "r1", "start": list(start), "goal": list(goal)}]})


@pytest.mark.parametrize("yaw0", [0.0, 0.2, 0.75])  # 0.41, 0.21 and -0.34 rad off the path's direction
def test_the_reference_leaves_along_the_heading_and_the_controller_follows_within_the_wheel_limits(yaw0):
    scn = _scenario((1.0, 1.0, yaw0), (4.0, 2.3))
    cfg = PlannerConfig()
    r = plan(scn).robots[0]
    ref = r.reference
    off = abs(float(wrap_angle(math.atan2(1.3, 3.0) - yaw0)))
    assert 1e-3 < off <= cfg.turn_threshold
    assert any(n.startswith(LEAVES_ALONG_NOTE) for n in r.notes), r.notes
    assert abs(float(wrap_angle(ref.yaw[0] - yaw0))) < 1e-4  # no heading step at the start
    assert np.all(ref.xy[0] == (1.0, 1.0)) and math.dist(ref.xy[-1], (4.0, 2.3)) < 1e-9
    assert r.peak_wheel_step <= cfg.max_wheel_acceleration * scn.sample_time + 1e-9
    # driven as the controller node drives it, from the robot's own heading at rest
    session = TrackingSession(scn.robot, scn.sample_time, make_controller("mernn", scn.robot,
                                                                          sample_time=scn.sample_time))
    run = simulate_session(session, validate_plan("map", "map", ref.t, ref.xy, ref.yaw),
                           np.array([1.0, 1.0, yaw0]), scn.robot, scn.sample_time)
    cmd = np.asarray(run.commands)
    step = float(np.abs(np.diff(np.vstack([np.zeros((1, 2)), cmd]), axis=0)).max())
    assert step < 0.06, step  # (0.198 m/s at 0.41 rad off before)
    assert run.reached and math.dist(np.asarray(run.poses)[-1][:2], (4.0, 2.3)) < 0.02


def test_no_bend_without_an_offset_or_where_it_would_not_keep_the_clearance():
    # on its path's direction: nothing to bend
    r = plan(_scenario((1.0, 1.0, math.atan2(1.3, 3.0)), (4.0, 2.3))).robots[0]
    assert not any(n.startswith(LEAVES_ALONG_NOTE) for n in r.notes)
    # beside a wall, facing 0.4 rad into it: bending down would leave less than radius + clearance (0.2 m)
    scn = _scenario((1.0, 0.203, -0.4), (4.0, 0.203))
    r = plan(scn).robots[0]
    assert not any(n.startswith(LEAVES_ALONG_NOTE) for n in r.notes), r.notes
    assert float(r.reference.y.min()) >= scn.safety_radius - 1e-9
    # asked not to (start_along_heading false): the reference starts along the path, the heading offset stays
    r = plan(_scenario((1.0, 1.0, 0.0), (4.0, 2.3)), config=PlannerConfig(start_along_heading=False)).robots[0]
    assert not any(n.startswith(LEAVES_ALONG_NOTE) for n in r.notes)
    assert abs(float(r.reference.yaw[0]) - math.atan2(1.3, 3.0)) < 0.01
    # beyond turn_threshold a turn in place as before
    r = plan(_scenario((1.0, 1.0, 1.5), (4.0, 2.3))).robots[0]
    assert not any(n.startswith(LEAVES_ALONG_NOTE) for n in r.notes)
    assert any("turns in place at the start" in n for n in r.notes), r.notes


def test_a_robot_that_leaves_along_its_heading_starts_at_its_start_yaw_alone_and_when_coordinated():
    """The reference's first heading is the start yaw to 1e-4 rad, also for a robot the fleet slows down (its timing
    is tuned along its solo reference's polyline, whose first chord points 7 mrad off a start that bends at once;
    the solo curve's own heading at its start was 7 mrad off too, from a first-order difference), and a robot that
    turns in place at its start keeps its turn (a fuzz trial's fleet, 2026-12-17)."""
    doc = {"name": "yaws", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 5.0, "ymax": 5.0}, "sample_time": 0.1,
           "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0},
           "clearance": 0.05, "nominal_speed": 0.15,
           "obstacles": [{"type": "rectangle", "min": [0.658, 2.741], "max": [1.195, 3.138]},
                         {"type": "circle", "center": [1.171, 1.747], "radius": 0.351},
                         {"type": "polygon", "vertices": [[4.018, 1.684], [4.047, 1.418], [4.131, 1.196]]}],
           "robots": [{"name": "robot1", "start": [2.056, 3.166, 0.1963], "goal": [3.804, 0.735]},
                      {"name": "robot2", "start": [1.74, 0.462, 0.6318], "goal": [2.899, 2.921]},
                      {"name": "robot3", "start": [2.426, 0.908, -1.3329], "goal": [2.447, 4.693]},
                      {"name": "robot4", "start": [3.936, 2.819, 2.9246], "goal": [0.421, 3.823, 2.8232]}]}
    cfg = PlannerConfig()
    alone = plan(parse_scenario({**doc, "robots": [doc["robots"][1]]})).robots[0]
    assert any(n.startswith(LEAVES_ALONG_NOTE) for n in alone.notes), alone.notes
    assert abs(float(wrap_angle(alone.reference.yaw[0] - 0.6318))) < 1e-4
    fleet = plan(parse_scenario(doc))
    slowed = fleet.robots[1]
    assert any(n.startswith(LEAVES_ALONG_NOTE) for n in slowed.notes)
    assert any("slows down" in n or "waits" in n for n in slowed.notes), slowed.notes
    for task, r in zip(doc["robots"], fleet.robots):
        yaw = np.unwrap(r.reference.yaw)
        assert float(np.abs(np.diff(yaw)).max()) <= cfg.turn_rate * 0.1 + 1e-9, r.name  # no heading step anywhere
        if any(n.startswith(LEAVES_ALONG_NOTE) for n in r.notes):
            assert abs(float(wrap_angle(r.reference.yaw[0] - task["start"][2]))) < 1e-4, r.name
    turned = fleet.robots[2]
    assert any(n.startswith("turns in place at the start") for n in turned.notes), turned.notes
    assert abs(float(wrap_angle(turned.reference.yaw[0] + 1.3329))) < 1e-9
