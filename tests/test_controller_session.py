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


def _turning_plan():
    """robot1 of config/turn_in_place.yaml as the planner plans it: a start turn, a drive, a turn to the goal yaw."""
    from pathlib import Path

    from mrnav_planner.planner import plan
    from mrnav_sim.model.scenario import load_scenario

    scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / "turn_in_place.yaml")
    ref = plan(scn).robots[0].reference
    return scn, validate_plan("map", "map", ref.t, ref.xy, ref.yaw)


def _drive(session, actuators, pose, t0, steps, dt, params):
    """The robot under ``session`` through ``actuators`` (latency, lag, acceleration limit): states, poses."""
    states, poses = [], [pose]
    for k in range(steps):
        out = session.update(t0 + k * dt, pose, actuators.wheels[0].copy())
        states.append(out.state)
        pose = step(pose, actuators.apply(np.asarray(out.wheel_speeds)[None])[0], dt, params)
        poses.append(pose)
    return states, np.array(poses)


@pytest.mark.parametrize("lag, latency, accel", [(0.0, 3, 0.0), (0.2, 3, 0.0), (0.2, 3, 0.5)])
def test_turns_behind_the_actuator_predictor_end_at_the_goal_yaw_and_reached_means_at_rest(lag, latency, accel):
    """With 3 steps of latency the goal was counted reached while the robot still turned (it ended 0.7 rad off);
    with a 0.2 s lag and a 0.5 m/s^2 limit too, the turns diverged and the robot drove metres off. The rotation law
    now sees the robot through the MERNN's actuator predictor, and the goal is reached where the robot comes to rest."""
    from mrnav_controller.control.controllers import make_controller, with_actuator_model
    from mrnav_sim.model.kinematics import wrap_angle
    from mrnav_sim.sim.disturbances import Actuators, Disturbances

    scn, p = _turning_plan()
    params, dt = scn.robot, scn.sample_time
    dist = Disturbances(actuator_time_constant_s=lag, command_latency_steps=latency, wheel_accel_limit_mps2=accel)
    controller = with_actuator_model(make_controller("mernn", params, sample_time=dt), params, dt, dist)
    s = TrackingSession(params, dt, controller, goal_tolerance=0.02, heading_tolerance=0.02)
    s.set_plan(p)
    start = scn.robots[0]
    pose = np.array([start.start[0], start.start[1], start.start_yaw or 0.0])
    steps = int(round((p.stamps[-1] - p.stamps[0]) / dt)) + 100
    states, poses = _drive(s, Actuators(1, dt, lag, accel, latency=latency), pose, float(p.stamps[0]), steps, dt,
                           params)
    assert State.FAULT not in states
    reached = states.index(State.GOAL_REACHED)
    assert all(st == State.GOAL_REACHED for st in states[reached:])
    goal = p.xy[-1]
    final = poses[-1]
    assert np.hypot(*(final[:2] - goal)) < 0.03
    assert abs(float(wrap_angle(p.yaw[-1] - final[2]))) < 0.03  # where it came to rest, not where it was counted
    # and it stayed near its path all along (the diverging turns left it metres off)
    path = p.xy
    off = np.min(np.hypot(poses[:, None, 0] - path[None, :, 0], poses[:, None, 1] - path[None, :, 1]), axis=1)
    assert off.max() < 0.1


def test_a_robot_far_off_its_path_is_stopped_as_lost_until_a_new_plan():
    s = TrackingSession(P, T, KanayamaController(P), goal_tolerance=0.01, retime_distance=0.3, fault_distance=1.0)
    s.set_plan(straight_plan(t0=0.0, n=101))
    out = s.update(2.0, np.array([0.2, 0.5, 0.0]), np.zeros(2))  # 0.5 m beside it: warned, still tracked
    assert out.state == State.TRACKING
    out = s.update(2.1, np.array([0.2, 1.5, 0.0]), np.zeros(2))  # 1.5 m off (a robot pushed or driven away)
    assert out.state == State.FAULT and "1.50 m off its path" in out.message and np.all(out.wheel_speeds == 0)
    assert any(level == "error" for level, _ in out.logs)
    assert s.update(2.2, np.array([0.2, 0.0, 0.0]), np.zeros(2)).state == State.FAULT  # latched, even back on it
    s.set_plan(straight_plan(t0=3.0, n=101))
    assert s.update(2.3, np.array([0.2, 1.5, 0.0]), np.zeros(2)).state == State.HOLDING  # a new plan: not lost


def test_a_re_plan_carrying_only_the_recent_past_is_taken_over():
    """The planner sends a re-plan without the past beyond a few seconds: the controller takes it over (state kept,
    no reset) when it agrees with the current reference on the samples both have; not when it starts after the
    latest odometry, nor off the sample grid, nor where it differs before the switch."""
    class Spy(KanayamaController):
        resets = 0

        def reset(self):
            Spy.resets += 1

    def trimmed(t_from, t_switch, bend):
        stamps = T * np.arange(101)
        x = 0.1 * stamps
        y = np.where(stamps >= t_switch, bend * (stamps - t_switch), 0.0)
        keep = stamps >= t_from - 1e-9
        return validate_plan("map", "map", stamps[keep], np.column_stack([x, y])[keep], np.zeros(keep.sum()))

    s = TrackingSession(P, T, Spy(P))
    s.set_plan(trimmed(0.0, 99.0, 0.0))
    run(s, np.zeros(3), 0.0, 31)  # tracked up to t = 3.0 s
    Spy.resets = 0
    logs = s.set_plan(trimmed(1.0, 3.5, 0.02))  # from 1.0 s on, the same up to the switch at 3.5 s
    assert Spy.resets == 0 and any("taken over" in text for _, text in logs)
    assert s.t0 == pytest.approx(1.0)
    out = s.update(3.1, np.array([0.31, 0.0, 0.0]), np.array([0.1, 0.1]))
    assert out.state == State.TRACKING and np.allclose(out.ref_pose[:2], [0.31, 0.0])  # the same place on it
    for plan in (trimmed(3.5, 3.6, 0.02),      # starts after the latest odometry
                 trimmed(1.0, 2.0, 0.02)):     # differs before now
        s2 = TrackingSession(P, T, Spy(P))
        s2.set_plan(trimmed(0.0, 99.0, 0.0))
        run(s2, np.zeros(3), 0.0, 31)
        Spy.resets = 0
        s2.set_plan(plan)
        assert Spy.resets == 1


def test_a_taken_over_plans_logged_peak_wheel_speed_leaves_out_the_past_it_carries():
    """A re-plan carries the recent past, driven under the previous plan: the log's peak reference wheel speed (and its
    saturation warning) is that of what is still to drive. Driven at 0.2 m/s up to 2 s, then at 0.05 m/s; the re-plan
    from 1 s on (the same up to its switch at 3.5 s, 0.02 m/s after it): the log said 0.200 m/s."""
    stamps = T * np.arange(101)

    def profile(speeds_until):  # [(until [s], speed [m/s]), ...] -> x [m] at every stamp
        v = np.select([stamps < u - 1e-9 for u, _ in speeds_until], [sp for _, sp in speeds_until], 0.0)
        return np.concatenate([[0.0], np.cumsum(v[:-1] * T)])

    def plan(x, t_from=0.0):
        keep = stamps >= t_from - 1e-9
        return validate_plan("map", "map", stamps[keep], np.column_stack([x, np.zeros_like(x)])[keep],
                             np.zeros(keep.sum()))

    s = TrackingSession(P, T, KanayamaController(P))
    logs = s.set_plan(plan(profile([(2.0, 0.2), (99.0, 0.05)])))
    assert any("peak reference wheel speed 0.200 m/s" in text for _, text in logs), logs
    run(s, np.zeros(3), 0.0, 31)  # tracked up to t = 3.0 s
    logs = s.set_plan(plan(profile([(2.0, 0.2), (3.5, 0.05), (99.0, 0.02)]), t_from=1.0))
    assert any("taken over" in text for _, text in logs)
    line = next(text for _, text in logs if "peak reference wheel speed" in text)
    assert "peak reference wheel speed 0.050 m/s from 3.00 s on" in line, line
    fresh = TrackingSession(P, T, KanayamaController(P))  # the whole plan to drive: its whole peak
    logs = fresh.set_plan(plan(profile([(2.0, 0.2), (3.5, 0.05), (99.0, 0.02)]), t_from=1.0))
    assert any(text.endswith("peak reference wheel speed 0.200 m/s") for _, text in logs), logs


def test_the_reference_in_force_is_stitched_from_the_plans_and_a_track_drops_its_past():
    from mrnav_planner.live.fleet_table import Track
    from mrnav_sim.launch.run_log import stitch_reference

    old = (np.array([0.0, 0.1, 0.2, 0.3]), np.arange(12.0).reshape(4, 3))
    new = (np.array([0.2, 0.3, 0.4]), -np.ones((3, 3)))
    t, poses = stitch_reference(old, new)
    assert np.allclose(t, [0.0, 0.1, 0.2, 0.3, 0.4]) and np.allclose(poses[:2], old[1][:2])
    assert np.all(poses[2:] == -1)  # the new plan from its first stamp on
    assert stitch_reference(None, new) is new and stitch_reference(old, (np.array([-1.0]), np.zeros((1, 3))))[0][0] == -1
    tr = Track(np.arange(10) * 0.5, np.column_stack([np.arange(10.0), np.zeros(10)]))
    assert tr.since(2.2).t[0] == 2.0 and len(tr.since(2.2).t) == 6  # from the sample at or before 2.2 s
    assert tr.since(-1.0) is tr and tr.since(100.0).t.tolist() == [4.5]


@pytest.mark.parametrize("yaw", [1.3, 2.5, -2.0])
def test_a_robot_held_where_it_stands_keeps_its_heading(yaw):
    """A plan that holds the start (start equals goal: two poses at one point, the start yaw): the reference keeps
    that heading, so the robot does not move at all (it swung towards yaw 0 in one step, 0.46 rad, before)."""
    from mrnav_controller.control.controllers import make_controller

    for controller in (KanayamaController(P), make_controller("mernn", P, sample_time=T)):
        s = TrackingSession(P, T, controller)
        pose0 = np.array([3.0, 0.4, yaw])
        s.set_plan(validate_plan("map", "map", np.array([0.0, T]), np.array([[3.0, 0.4], [3.0, 0.4]]),
                                 np.array([yaw, yaw])))
        assert s.ref_poses[:, 2] == pytest.approx([yaw, yaw])
        pose, states, cmds, last = run(s, pose0, 0.0, 20)
        assert np.abs(cmds).max() < 0.01, (type(controller).__name__, cmds[:3])
        assert abs(pose[2] - yaw) < 0.005 and np.hypot(*(pose[:2] - pose0[:2])) < 0.001
        assert states[-1] == State.GOAL_REACHED
