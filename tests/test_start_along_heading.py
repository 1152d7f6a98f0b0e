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
    assert abs(float(wrap_angle(ref.yaw[0] - yaw0))) < 0.01  # no heading step at the start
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
