"""The controller node's pure logic: states, timed reference, homing, resume, malformed inputs."""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_sim.model.kinematics import RobotParams, step
from mrnav_controller.control.controllers import KanayamaController
from mrnav_controller.control.session import PlanError, State, TrackingSession, validate_plan

P = RobotParams()
T = 0.1


def straight_plan(t0=1.0, n=31, speed=0.1):
    stamps = t0 + T * np.arange(n)
    xy = np.column_stack([speed * T * np.arange(n), np.zeros(n)])
    return validate_plan("map", "map", stamps, xy, np.zeros(n))


def run(session, pose, t_from, steps, measured=np.zeros(2)):
    states, cmds = [], []
    for k in range(steps):
        t = t_from + k * T
        out = session.update(t, pose, measured)
        states.append(out.state)
        cmds.append(out.wheel_speeds)
        pose = step(pose, out.wheel_speeds, T, P)
        measured = out.wheel_speeds
    return pose, states, np.array(cmds), out


def test_holds_tracks_homes_and_stops_at_the_goal():
    s = TrackingSession(P, T, KanayamaController(P), goal_tolerance=0.01)
    assert s.update(0.0, np.zeros(3), np.zeros(2)).state == State.WAITING_FOR_PLAN
    s.set_plan(straight_plan(t0=1.0))
    pose, states, cmds, last = run(s, np.array([0.0, 0.0, 0.0]), 0.0, 60)
    assert states[:10] == [State.HOLDING] * 10 and np.all(cmds[:10] == 0)
    assert states[10] == State.TRACKING and cmds[10][0] == pytest.approx(0.1)
    assert State.GOAL_REACHED in states
    first_goal = states.index(State.GOAL_REACHED)
    assert all(st == State.GOAL_REACHED for st in states[first_goal:])
    assert np.all(cmds[first_goal:] == 0)
    assert abs(pose[0] - 0.3) < 0.01 and last.progress == 1.0


def test_homing_closes_a_residual_after_the_reference_end():
    s = TrackingSession(P, T, KanayamaController(P), goal_tolerance=0.01)
    s.set_plan(straight_plan(t0=0.0))
    # Past the end of the reference, 5 cm short of the goal: HOMING until within tolerance.
    pose, states, cmds, _ = run(s, np.array([0.25, 0.0, 0.0]), 3.5, 50)
    assert states[0] == State.HOMING and cmds[0][0] > 0
    assert states[-1] == State.GOAL_REACHED
    assert np.hypot(pose[0] - 0.3, pose[1]) <= 0.01


def test_resume_retimes_from_the_closest_path_point():
    s = TrackingSession(P, T, KanayamaController(P), goal_tolerance=0.01, retime_distance=0.3)
    n = 101
    xy = np.column_stack([0.1 * T * np.arange(n), np.zeros(n)])  # 1 m in 10 s
    s.set_plan(validate_plan("map", "map", T * np.arange(n), xy, np.zeros(n)))
    # Predecessor killed at 0.2 m; now t = 8 s, the timed reference is at 0.8 m.
    out = s.update(8.0, np.array([0.2, 0.0, 0.0]), np.zeros(2))
    assert out.state == State.TRACKING
    assert any("re-timed" in text for _, text in out.logs)
    assert out.ref_pose[0] == pytest.approx(0.2, abs=1e-9)
    assert s.t0 == pytest.approx(8.0 - 20 * T)
    pose, states, _, _ = run(s, np.array([0.2, 0.0, 0.0]), 8.1, 100)
    assert states[-1] == State.GOAL_REACHED and abs(pose[0] - 1.0) < 0.01


@pytest.mark.parametrize("frame, stamps, xy, reason", [
    ("map", [], np.zeros((0, 2)), "empty"),
    ("odom", [0.0, 0.1], [[0, 0], [0.01, 0]], "frame"),
    ("map", [0.0, 0.1], [[0, 0], [np.nan, 0]], "NaN"),
    ("map", [0.0, 0.1, 0.1], [[0, 0], [0.01, 0], [0.02, 0]], "increase"),
])
def test_malformed_plans_give_a_reason_and_zero_command(frame, stamps, xy, reason):
    with pytest.raises(PlanError, match=reason):
        validate_plan(frame, "map", stamps, xy, np.zeros(len(stamps)))
    s = TrackingSession(P, T, KanayamaController(P))
    s.set_plan(straight_plan())
    logs = s.set_plan(None, f"because {reason}")
    assert logs and logs[0][0] == "error" and reason in logs[0][1]
    out = s.update(2.0, np.zeros(3), np.zeros(2))
    assert out.state == State.FAULT and reason in out.message and np.all(out.wheel_speeds == 0)


def test_nan_odometry_and_missing_controller_are_faults_with_zero_command():
    s = TrackingSession(P, T, KanayamaController(P))
    s.set_plan(straight_plan(t0=0.0))
    out = s.update(1.0, np.array([np.nan, 0.0, 0.0]), np.zeros(2))
    assert out.state == State.FAULT and "NaN" in out.message and np.all(out.wheel_speeds == 0)
    assert out.logs and "NaN" in out.logs[0][1]
    assert s.update(1.1, np.array([0.1, 0.0, 0.0]), np.zeros(2)).state == State.TRACKING  # recovers
    dead = TrackingSession(P, T, None, fault_reason="cannot use MERNN model x: file not found")
    out = dead.update(0.0, np.zeros(3), np.zeros(2))
    assert out.state == State.FAULT and "file not found" in out.message and np.all(out.wheel_speeds == 0)


def test_a_new_plan_resets_the_controller_state():
    class Spy(KanayamaController):
        resets = 0

        def reset(self):
            Spy.resets += 1

    s = TrackingSession(P, T, Spy(P))
    s.set_plan(straight_plan())
    s.set_plan(straight_plan())           # identical: ignored, keeps progress
    s.set_plan(straight_plan(t0=2.0))
    assert Spy.resets == 2
