"""Turns in place (start and goal yaw): the planner's rotation segments, the reference's wheel speeds, the
in-place rotation law and the controller session that switches between it and the tracking controller."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds, step, wrap_angle
from mrnav_sim.model.scenario import load_scenario
from mrnav_sim.model.turn_errors import turn_errors, turn_in_place_steps
from mrnav_planner.fleet import coordinator_setup
from mrnav_planner.config import PlannerConfig
from mrnav_planner.path.timing import Timed
from mrnav_planner.path.turns import TurnLimits, add_turns, turn_profile
from mrnav_planner.planner import plan
from mrnav_controller.control.controllers import KanayamaController, make_controller
from mrnav_controller.control.rotation import RotationGains, rotation_wheel_speeds
from mrnav_controller.control.session import State, TrackingSession, validate_plan
from mrnav_controller.evaluation.turn_tracking import path_deviation, simulate_session, turn_metrics

from conftest import CONFIG

P = RobotParams()
T = 0.1
LIMITS = TurnLimits(turn_rate=1.0, ramp_time=1.0, max_acceleration=0.25, robot=P)
TURNS = CONFIG / "turn_in_place.yaml"


# --------------------------------------------------------------------------- the rotation segment
@pytest.mark.parametrize("yaw_from, yaw_to", [(0.0, 0.05), (0.3, 1.8), (3.1, -3.1), (math.pi, 0.0), (1.0, -2.0)])
def test_turn_profile_turns_the_short_way_within_the_wheel_and_acceleration_limits(yaw_from, yaw_to):
    yaws = turn_profile(yaw_from, yaw_to, T, LIMITS)
    delta = float(wrap_angle(yaw_to - yaw_from))
    assert yaws[0] == yaw_from and yaws[-1] == pytest.approx(yaw_from + delta, abs=1e-12)
    steps = np.diff(yaws)
    assert np.all(steps * math.copysign(1.0, delta) >= 0)  # monotone, the short way round
    # the wheel speeds that turn the model through these headings on the spot
    xy = np.zeros((len(yaws), 2))
    _, wheels = reference_wheel_speeds(xy, T, P, initial_yaw=yaw_from, turn_yaw=yaws)
    assert np.allclose(wheels[:, 0], -wheels[:, 1])                # zero speed: a pure turn
    half = 0.5 * P.wheel_base
    assert np.max(np.abs(wheels)) <= LIMITS.turn_rate * half + 1e-12
    accel = np.abs(np.diff(np.concatenate([[0.0], wheels[:, 1], [0.0]]))) / T
    assert np.max(accel) <= LIMITS.max_acceleration + 1e-9       # raised-cosine ramps from and to rest


def test_turn_rate_is_lowered_to_the_wheel_and_acceleration_limits():
    slow = RobotParams(max_wheel_speed=0.05)
    assert TurnLimits(1.0, 1.0, 0.25, slow).peak_turn_rate() == pytest.approx(0.05 / 0.1)
    assert TurnLimits(5.0, 1.0, 0.25, P).peak_turn_rate() == pytest.approx(0.25 * 2.0 / (math.pi * 0.1))
    yaws = turn_profile(0.0, 3.0, T, TurnLimits(1.0, 1.0, 0.25, slow))
    assert np.max(np.abs(np.diff(yaws))) / T * 0.1 <= 0.05 + 1e-12


def _timed_line(heading: float, n: int = 30) -> Timed:
    s = np.linspace(0.0, 1.0, n)
    xy = np.column_stack([1.0 + s * math.cos(heading), 2.0 + s * math.sin(heading)])
    return Timed(s=s, xy=xy, yaw=np.full(n, heading), speed=0.15, peak_wheel_speed=0.15)


def test_add_turns_only_beyond_the_threshold_at_the_start_and_always_for_a_goal_yaw():
    timed = _timed_line(0.5)
    same, notes = add_turns(timed, T, LIMITS, start_yaw=0.6, goal_yaw=None, threshold=0.3)
    assert same is timed and notes == []
    turned, notes = add_turns(timed, T, LIMITS, start_yaw=0.5 + math.pi, goal_yaw=-1.0, threshold=0.3)
    assert len(notes) == 2
    r0 = len(turn_profile(0.5 + math.pi, 0.5, T, LIMITS)) - 1
    r1 = len(turn_profile(0.5, -1.0, T, LIMITS)) - 1
    assert len(turned.xy) == len(timed.xy) + r0 + r1
    # the turns are samples at one position whose orientation changes, the path in between is unchanged
    assert np.all(turned.xy[: r0 + 1] == timed.xy[0]) and np.all(turned.xy[-r1 - 1:] == timed.xy[-1])
    assert np.array_equal(turned.xy[r0: r0 + len(timed.xy)], timed.xy)
    assert turned.yaw[0] == pytest.approx(float(wrap_angle(0.5 + math.pi)))
    assert turned.yaw[r0] == pytest.approx(0.5) and turned.yaw[-1] == pytest.approx(-1.0)
    assert np.count_nonzero(turn_in_place_steps(np.column_stack([turned.xy, turned.yaw]))) == r0 + r1


def test_planned_reference_turns_at_start_and_goal_and_keeps_its_wheels_within_limits():
    scn = load_scenario(TURNS)
    result = plan(scn, seed=0)
    for task, r in zip(scn.robots, result.robots):
        ref = r.reference
        poses = np.column_stack([ref.x, ref.y, ref.yaw])
        turning = turn_in_place_steps(poses)
        assert ref.yaw[0] == pytest.approx(float(wrap_angle(task.start_yaw)), abs=1e-9)
        assert ref.yaw[-1] == pytest.approx(task.goal_yaw, abs=1e-9)
        assert turning[0] and turning[-1], r.notes
        k = int(np.argmin(turning))            # the start turn ends facing along the first chord
        chord = np.arctan2(ref.y[k + 1] - ref.y[k], ref.x[k + 1] - ref.x[k])
        assert abs(float(wrap_angle(ref.yaw[k] - chord))) < 0.05
        assert (ref.x[0], ref.y[0]) == task.start and (ref.x[-1], ref.y[-1]) == pytest.approx(task.goal)
        _, wheels = reference_wheel_speeds(ref.xy, T, scn.robot, initial_yaw=float(ref.yaw[0]), turn_yaw=ref.yaw)
        assert r.peak_wheel_speed == pytest.approx(float(np.max(np.abs(wheels))))
        assert r.peak_wheel_speed <= scn.robot.max_wheel_speed
        steps = np.abs(np.diff(np.vstack([np.zeros((1, 2)), wheels, np.zeros((1, 2))]), axis=0))
        assert r.peak_wheel_step == pytest.approx(float(steps.max())) and r.peak_wheel_step > 0
        assert any("turns in place at the start" in n for n in r.notes)


def test_a_velocity_tuned_motion_gets_its_turns_back_in_its_wait_at_the_start():
    scn = load_scenario(TURNS)
    cfg = PlannerConfig()
    heading = 0.0
    wait, moving = 60, 40
    xy = np.vstack([np.repeat([scn.robots[0].start], wait, axis=0),
                    np.column_stack([scn.robots[0].start[0] + 0.01 * np.arange(1, moving + 1),
                                     np.full(moving, scn.robots[0].start[1])])])
    yaw = np.full(len(xy), heading)
    out_xy, out_yaw, delayed = coordinator_setup.tuned_with_turns(scn, cfg, 0, xy, yaw)
    assert delayed == 0                                   # the 4 s turn fits in the 6 s wait
    assert np.array_equal(out_xy[: len(xy)], xy)          # same motion, same timing
    assert out_yaw[0] == pytest.approx(float(wrap_angle(scn.robots[0].start_yaw)))
    assert out_yaw[-1] == pytest.approx(scn.robots[0].goal_yaw)
    short = np.vstack([xy[wait - 1:]])                    # no wait: the turn delays the motion
    out_xy, _, delayed = coordinator_setup.tuned_with_turns(scn, cfg, 0, short, np.full(len(short), heading))
    assert delayed > 0 and np.array_equal(out_xy[delayed: delayed + len(short)], short)


def test_fleet_coordination_keeps_the_turns_and_the_separation():
    from mrnav_planner.fleet.coordination import first_conflict

    scn = load_scenario(CONFIG / "swap_two_robots.yaml")
    a, b = scn.robots
    scn = dataclasses.replace(scn, robots=(dataclasses.replace(a, start_yaw=math.pi, goal_yaw=0.5),
                                           dataclasses.replace(b, start_yaw=0.0, goal_yaw=-2.0)))
    result = plan(scn, seed=0)
    trajectories = []
    for task, r in zip(scn.robots, result.robots):
        ref = r.reference
        assert ref.yaw[0] == pytest.approx(float(wrap_angle(task.start_yaw)))
        assert ref.yaw[-1] == pytest.approx(task.goal_yaw)
        assert turn_in_place_steps(np.column_stack([ref.x, ref.y, ref.yaw]))[0]
        k0 = int(round(ref.t[0] / scn.sample_time))
        trajectories.append(np.vstack([np.repeat(ref.xy[:1], k0, axis=0), ref.xy]))
    assert first_conflict(trajectories[0], trajectories[1:], 2 * scn.robot.radius + scn.clearance) is None


def test_a_robot_on_a_detour_is_noted_for_the_turns_its_reference_holds_not_its_first_choices():
    """Six robots docking with a yaw at every start and goal: d5's first choice needed a turn at the start, the
    detour it drives (0.35 rad off its start heading, under the threshold) needs none, yet its note said it turned.
    Every robot's turn notes must say what its reference does."""
    from mrnav_sim.model.scenario import parse_scenario

    start_note, goal_note = "turns in place at the start to face along its path", "turns in place at the goal to its goal yaw"

    starts = [(1.0, 0.0), (2.2, 3.1416), (3.4, -1.5708), (4.6, 2.5), (5.8, -2.9), (7.0, 1.0)]
    goals = [(7.0, 3.1416), (5.8, 1.5708), (4.6, 1.5708), (3.4, 1.5708), (2.2, 1.5708), (1.0, -1.5708)]
    scn = parse_scenario({
        "name": "docking", "workspace": {"xmin": 0, "ymin": 0, "xmax": 8, "ymax": 4.8}, "sample_time": 0.1,
        "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0},
        "clearance": 0.05, "nominal_speed": 0.15,
        "obstacles": [{"type": "circle", "center": [4.0, 2.6], "radius": 0.4}],
        "robots": [{"name": f"d{i + 1}", "start": [x, 1.0, a], "goal": [gx, 4.45, b]}
                   for i, ((x, a), (gx, b)) in enumerate(zip(starts, goals))]})
    result = plan(scn, seed=0)
    detours = 0
    for r in result.robots:
        ref = r.reference
        moving = np.flatnonzero(np.any(np.diff(ref.xy, axis=0) != 0.0, axis=1))
        turned = np.abs(np.asarray(wrap_angle(np.diff(ref.yaw)))) > 0.0
        assert (start_note in r.notes) == bool(turned[:moving[0]].any()), (r.name, r.notes)
        assert (goal_note in r.notes) == bool(turned[moving[-1] + 1:].any()), (r.name, r.notes)
        detours += any("instead of the first-choice path" in n for n in r.notes)
    assert detours >= 1  # the case the test is about: a robot off its first choice


# --------------------------------------------------------------------------- the reference's wheel speeds
def test_reference_wheel_speeds_turn_on_the_spot_where_the_given_yaw_changes():
    xy = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.05, 1.0]])
    yaw = np.array([0.0, 0.1, 0.3, 0.3])
    poses, wheels = reference_wheel_speeds(xy, T, P, initial_yaw=0.0, turn_yaw=yaw)
    # w = 0.1 rad / 0.1 s = 1 rad/s: wheels -+ w l / 2 = -+0.1 m/s; then 2 rad/s; then a chord at heading 0
    assert np.allclose(wheels[0], [-0.1, 0.1]) and np.allclose(wheels[1], [-0.2, 0.2])
    assert poses[2, 2] == pytest.approx(0.3) and poses[3, 2] == pytest.approx(0.0)
    pose = poses[0]
    for k in range(3):  # the model driven by these wheel speeds lands exactly on the reference poses
        pose = step(pose, wheels[k], T, P)
        assert np.allclose(pose, poses[k + 1], atol=1e-12)
    # without turn_yaw a robot at rest keeps its heading (as before)
    _, still = reference_wheel_speeds(xy, T, P, initial_yaw=0.0)
    assert np.allclose(still[:2], 0.0)
    with pytest.raises(ValueError, match="turn_yaw"):
        reference_wheel_speeds(xy, T, P, turn_yaw=yaw[:2])


# --------------------------------------------------------------------------- the rotation law
def test_rotation_law_feeds_the_turn_rate_forward_and_corrects_heading_and_along_track_errors():
    ff = np.array([-0.05, 0.05])  # 0.5 rad/s on the spot
    speeds, sat = rotation_wheel_speeds(np.zeros(3), ff, None, T, P)
    assert np.allclose(speeds, ff) and not sat
    g = RotationGains()
    left, right = rotation_wheel_speeds(np.array([0.0, 0.0, 0.1]), np.zeros(2), None, T, P)[0]
    assert right == pytest.approx(0.5 * P.wheel_base * g.k_heading * 0.1) and left == pytest.approx(-right)
    forward = rotation_wheel_speeds(np.array([0.01, 0.0, 0.0]), np.zeros(2), None, T, P)[0]
    assert np.allclose(forward, g.k_position * 0.01)                  # reference ahead: both wheels forward
    damped = rotation_wheel_speeds(np.array([0.0, 0.0, 0.1]), np.zeros(2), 0.2, T, P)[0]
    assert damped[1] < right                                          # error shrinking: the derivative brakes
    big, sat = rotation_wheel_speeds(np.array([0.0, 0.0, 3.0]), np.array([-0.9, 0.9]), None, T, P)
    assert sat and np.max(np.abs(big)) == pytest.approx(P.max_wheel_speed)
    with pytest.raises(ValueError):
        RotationGains(k_heading=-1.0)
    with pytest.raises(ValueError):
        rotation_wheel_speeds(np.zeros(3), ff, None, 0.0, P)


def test_rotation_law_closes_a_heading_error_on_the_spot():
    pose = np.array([1.0, 1.0, 0.0])
    ref = np.array([1.0, 1.0, 0.8])
    previous = None
    for _ in range(40):
        from mrnav_controller.network.features import robot_frame_errors

        errors = np.array(robot_frame_errors(pose, ref))
        cmd, _ = rotation_wheel_speeds(errors, np.zeros(2), previous, T, P)
        previous = float(errors[2])
        pose = step(pose, cmd, T, P)
    assert abs(float(wrap_angle(ref[2] - pose[2]))) < 1e-4
    assert math.dist(pose[:2], ref[:2]) < 1e-12


# --------------------------------------------------------------------------- the session switching laws
def _turn_plan(scn, index: int = 0):
    r = plan(scn, seed=0).robots[index]
    ref = r.reference
    return validate_plan("map", "map", ref.t, ref.xy, ref.yaw), ref


@pytest.mark.parametrize("controller", ["mernn", "kanayama"])
def test_robot_started_facing_away_turns_first_stays_on_its_path_and_ends_at_its_goal_yaw(controller):
    scn = load_scenario(TURNS)
    task = scn.robots[0]
    p, ref = _turn_plan(scn)
    session = TrackingSession(scn.robot, scn.sample_time, make_controller(controller, scn.robot,
                                                                          sample_time=scn.sample_time))
    run = simulate_session(session, p, np.array([*task.start, task.start_yaw]), scn.robot, scn.sample_time)
    m = turn_metrics(run)
    assert run.reached
    assert m["max_path_deviation_m"] < 0.02 and m["max_position_error_m"] < 0.02
    assert m["max_turn_position_error_m"] < 1e-3 and m["max_turn_end_yaw_error_rad"] < 0.02
    assert abs(m["final_yaw_error_rad"]) <= session.heading_tolerance
    # the in-place law drove the turns; the robot did not move while it turned
    assert run.turning[0] and run.turning[-2]
    spot = run.ref_poses[run.turning, :2]
    assert np.all(np.hypot(*(run.poses[run.turning, :2] - spot).T) < 1e-3)
    assert set(map(tuple, np.round(spot, 9))) == {task.start, tuple(np.round(ref.xy[-1], 9))}
    # no wheel-speed jump where the laws switch: within the planner's 0.25 m/s^2 per step of T
    change = np.max(np.abs(np.diff(run.commands, axis=0)), axis=1)
    switches = np.flatnonzero(run.turning[:-1] != run.turning[1:])
    assert len(switches) >= 2 and np.max(change[switches]) <= PlannerConfig().max_acceleration * T


def test_without_the_start_turn_the_robot_facing_away_leaves_its_path():
    # Why the turns exist: the same start with a plan that does not turn first (threshold above pi).
    scn = load_scenario(TURNS)
    task = scn.robots[0]
    r = plan(scn, seed=0, config=PlannerConfig(turn_threshold=4.0)).robots[0]
    p = validate_plan("map", "map", r.reference.t, r.reference.xy, r.reference.yaw)
    session = TrackingSession(scn.robot, scn.sample_time, make_controller("mernn", scn.robot,
                                                                          sample_time=scn.sample_time))
    run = simulate_session(session, p, np.array([*task.start, task.start_yaw]), scn.robot, scn.sample_time)
    assert turn_metrics(run)["max_position_error_m"] > 0.03


def test_session_without_turns_builds_the_same_reference_as_before():
    scn = load_scenario(CONFIG / "swap_two_robots.yaml")
    r = plan(scn, seed=0).robots[0]
    session = TrackingSession(scn.robot, scn.sample_time, KanayamaController(scn.robot))
    session.set_plan(validate_plan("map", "map", r.reference.t, r.reference.xy, r.reference.yaw))
    poses, speeds = reference_wheel_speeds(r.reference.xy, scn.sample_time, scn.robot)
    assert not session.turning.any()
    assert np.allclose(session.ref_poses, poses, atol=1e-9) and np.allclose(session.ref_speeds, speeds, atol=1e-9)


def test_goal_is_reached_only_once_the_heading_is_within_tolerance_after_a_final_turn():
    yaw = turn_profile(0.0, 1.0, T, LIMITS)
    stamps = np.arange(len(yaw)) * T
    xy = np.ones((len(yaw), 2))
    session = TrackingSession(P, T, KanayamaController(P), heading_tolerance=0.02)
    session.set_plan(validate_plan("map", "map", stamps, xy, yaw))
    out = session.update(float(stamps[-1]), np.array([1.0, 1.0, yaw[-1] - 0.2]), np.zeros(2))
    assert out.state == State.HOMING and "goal yaw" in out.message and out.wheel_speeds[1] > 0
    out = session.update(float(stamps[-1]) + T, np.array([1.0, 1.0, yaw[-1] - 0.01]), np.zeros(2))
    assert out.state == State.GOAL_REACHED


def test_turn_errors_report_position_during_turns_and_heading_after_them():
    ref = np.array([[0, 0, 0.0], [0, 0, 0.5], [0, 0, 1.0], [0.1, 0, 1.0], [0.2, 0, 1.0]])
    pose = ref.copy()
    pose[1, 0] = 0.004     # drifted while turning
    pose[2, 2] = 0.97      # 0.03 rad short at the end of the turn
    position, heading = turn_errors(ref, pose)
    assert position == pytest.approx(0.004) and heading == pytest.approx(0.03)
    assert turn_errors(ref[2:], pose[2:]) == (None, None)
    assert path_deviation(np.array([[0.1, 0.05]]), ref[:, :2])[0] == pytest.approx(0.05)


def test_a_turn_first_is_no_start_delay_in_a_fleet():
    # A turn's first sample holds the heading, as the robot planned alone holds it: in a fleet that sample was
    # counted as a 0.1 s start delay "to keep clear of other robots" (a robot that only turns, far from the rest)
    from mrnav_sim.model.scenario import parse_scenario

    scn = parse_scenario({"name": "turner", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 7.0, "ymax": 7.0},
                          "robots": [{"name": "robot1", "start": [0.5, 1.0], "goal": [6.5, 1.0]},
                                     {"name": "robot2", "start": [2.5, 4.6, 0.0], "goal": [2.5, 4.6, 1.57]}]})
    fleet = {r.name: r for r in plan(scn, seed=0).robots}
    alone = plan(dataclasses.replace(scn, robots=scn.robots[1:]), seed=0).robots[0]
    turner = fleet["robot2"]
    assert turner.start_delay_s == 0.0 and not any("start delayed" in n for n in turner.notes), turner.notes
    assert np.array_equal(turner.reference.t, alone.reference.t)
    assert np.array_equal(turner.reference.yaw, alone.reference.yaw)
    for r in plan(load_scenario(TURNS), seed=0).robots:  # two robots, each turning first
        assert r.start_delay_s == 0.0 and r.reference.t[0] == 0.0, (r.name, r.start_delay_s, r.notes)
