"""Take-overs of re-planned references (pure cores, no ROS): what the controller gets at a switch.

The controller derives its reference headings and wheel speeds from a plan with
:func:`mrnav_sim.model.kinematics.reference_wheel_speeds` (chord headings, the plan's yaw on the spot).
A re-planned reference must be one it can follow from the switch on: no jump in position or heading
(a heading jump of D rad in one 0.1 s sample needs about D m/s at a wheel), wheel speeds that change
per step by no more than the acceleration limit allows, and a turn in place wherever the robot faces
away from its new path. These tests take the paper fleet, give robot2 a goal behind it (a start turn)
and cut in at many switch instants: during the turn, while it drives, on curves.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.kinematics import reference_wheel_speeds, wrap_angle
from mrnav_sim.model.scenario import load_scenario

from mrnav_planner.config import PlannerConfig
from mrnav_planner.live import replan as replan_module
from mrnav_planner.live.feasibility import wheel_speed_problem
from mrnav_planner.live.fleet_table import FleetTable, Track
from mrnav_planner.live.replan import LivePlanner, switch_time
from mrnav_planner.live.stopping import heading_at, stop_along, wheel_steps
from mrnav_planner.fleet import coordination
from mrnav_planner.planner import PlanningError, plan

from conftest import CONFIG

GOAL_BEHIND = (1.0, 6.3)  # robot2 parks at (3.72, 4.73) facing about east: this goal is behind it


@pytest.fixture(scope="module")
def fleet():
    """The paper fleet after its mission, tracks with their published headings (as the goal server keeps them),
    and robot2's track to a goal behind it (a start turn first)."""
    scn = load_scenario(CONFIG / "paper_three_robots.yaml")
    p = plan(scn, seed=0)
    table = FleetTable({r.name: Track(np.asarray(r.reference.t, float), r.reference.xy,
                                      np.asarray(r.reference.yaw, float)) for r in p.robots})
    live = LivePlanner(scn, PlannerConfig(), seed=0)
    t0 = switch_time(max(tr.end for tr in table.tracks.values()) + 1.0, scn.sample_time, 0.3)
    got = live.replan(table, "robot2", GOAL_BEHIND, t0)
    assert any("turns in place at the start" in n for n in got.notes)
    table.tracks["robot2"] = got.track
    return scn, table, live, t0


def _limit(live) -> float:
    """The per-step change of the reference speed the acceleration limit allows [m/s]."""
    return live.cfg.max_acceleration * live.scn.sample_time


def _controller_reference(track: Track, t_from: float, dt: float, robot):
    """(poses, wheel speeds) the controller derives from ``track`` from ``t_from`` [s] on."""
    keep = track.t >= t_from - 1e-9
    yaw = np.unwrap(track.yaw[keep])
    return reference_wheel_speeds(track.xy[keep], dt, robot, initial_yaw=float(yaw[0]), turn_yaw=yaw)


def test_take_overs_at_any_instant_keep_heading_and_speeds_continuous(fleet):
    """The cause of the off-path drive: a switch in the middle of a turn in place took the robot's heading *now*
    (not at the switch) as the new start heading, and a cancel there snapped the heading back to the chord's;
    a heading jump of up to 2 rad in one sample, about 2 m/s at a wheel. From every switch instant (turn and
    drive), stop and re-plan give references within the wheel-speed limit, continuous in heading and speed."""
    scn, table, live, t0 = fleet
    dt, robot = scn.sample_time, scn.robot
    old = table.tracks["robot2"]
    turn_rate = live.cfg.turn_rate
    checked_in_turn = 0
    for t_s in np.round(np.arange(t0 + dt, t0 + 9.0, 0.3), 6):
        in_turn = np.allclose(old.position(t_s), old.position(t_s + dt)) and \
            abs(wrap_angle(heading_at(old, t_s + dt) - heading_at(old, t_s))) > 1e-6
        checked_in_turn += in_turn
        canceled = live.stop(table, "robot2", t_s)
        sub = FleetTable(dict(table.tracks), {})
        got = live.replan(sub, "robot2", (4.5, 4.5), t_s)  # may need a turn of its own after the stop
        for new in (canceled, got.track):
            yaw = np.unwrap(new.yaw[new.t >= t_s - dt - 1e-9])
            # the heading continues through the switch: at most a turn step at the planner's turn rate
            assert np.max(np.abs(np.diff(yaw))) <= turn_rate * dt * 1.01 + 0.02, t_s
            keep = new.t >= t_s - dt - 1e-9
            assert wheel_speed_problem(new.xy[keep], new.yaw[keep], t_s - dt, dt, robot) is None, t_s
            poses, speeds = _controller_reference(new, t_s - dt, dt, robot)
            assert np.max(np.abs(speeds)) <= robot.max_wheel_speed
            # the controller's reference heading follows the plan's at the switch (no turn left out)
            assert abs(wrap_angle(poses[1, 2] - heading_at(old, t_s))) < 0.05, t_s
            v = speeds.mean(axis=1)
            assert np.max(np.abs(np.diff(v))) <= _limit(live) * 1.001 + 1e-9, t_s
        # wherever the new path leaves in another direction than the robot faces, it turns on the spot first
        after = got.track.t >= t_s - 1e-9
        xy, yaw = got.track.xy[after], np.unwrap(got.track.yaw[after])
        d = np.diff(xy, axis=0)
        first_move = int(np.argmax(np.hypot(*d.T) > 1e-9))
        leave = math.atan2(d[first_move, 1], d[first_move, 0])
        assert abs(wrap_angle(leave - yaw[first_move])) <= live.cfg.turn_threshold + 0.05, t_s
    assert checked_in_turn >= 3  # the instants include several inside the start turn


def test_stop_on_a_curve_keeps_the_wheel_speeds_within_the_acceleration_limit(fleet):
    """The stop runs along a smooth curve through the track's samples: on an arc (radius 0.4 m, 0.15 m/s) the
    wheel speeds change by at most the acceleration limit per step, from the step into the stop on (along the
    polyline between the samples they rippled by about v kappa l / 2 = 0.04 m/s)."""
    scn, _, live, _ = fleet
    dt, robot = scn.sample_time, scn.robot
    t = np.arange(0.0, 30.0 + 1e-9, dt)
    ang = 0.15 * t / 0.4
    arc = Track(t, np.column_stack([0.4 * np.cos(ang), 0.4 * np.sin(ang)]), ang + math.pi / 2)
    for t_s in np.round(np.arange(5.0, 6.0, 0.1), 6):
        stop = stop_along(arc, t_s, dt, live.cfg.ramp_time, max_acceleration=live.cfg.max_acceleration, robot=robot)
        steps = wheel_steps(arc.samples(t_s - 2 * dt, dt, 2), stop.xy, stop.yaw, dt, robot)
        assert steps.max() <= _limit(live) * (1.0 + 1e-6), t_s
        assert np.hypot(*np.diff(stop.xy[-2:], axis=0)[0]) < 1e-3  # it comes to rest
        r = np.hypot(*stop.xy.T)
        assert np.max(np.abs(r - 0.4)) < 1e-4  # on the arc


def test_fallback_keeps_the_start_turn(fleet, monkeypatch):
    """When the restored start turn would delay the motion into another robot, the re-plan turns first and
    places the motion after the turn: it never drives off without its turn (the former fall-back did, with a
    heading jump the controller could not follow)."""
    scn, table, live, t0 = fleet
    real_place = replan_module.TurningCoordinator.place
    calls = []

    def first_blocked(self, i, others, goals):
        calls.append(len(self.first[0].solo_xy))
        if len(calls) == 1:
            return coordination.Blocked(tuple(self.first[0].solo_xy[0]), -1, 0)
        return real_place(self, i, others, goals)

    monkeypatch.setattr(replan_module.TurningCoordinator, "place", first_blocked)
    sub = FleetTable({n: tr for n, tr in table.tracks.items() if n != "robot2"}, {})
    sub.tracks["robot2"] = table.tracks["robot2"].until(t0)  # parked where it was before its goal
    got = live.replan(sub, "robot2", GOAL_BEHIND, t0)
    assert len(calls) == 2 and calls[1] < calls[0]  # placed again, with the turn taken off the motion
    assert any("after its turn in place" in n for n in got.notes)
    new, dt = got.track, scn.sample_time
    keep = new.t >= t0 - dt - 1e-9
    assert wheel_speed_problem(new.xy[keep], new.yaw[keep], t0 - dt, dt, scn.robot) is None
    still = np.all(new.xy[keep][1:] == new.xy[keep][0], axis=1)
    assert still[: 10].all()  # the turn on the spot comes first
    assert np.ptp(np.unwrap(new.yaw[keep][: int(np.argmin(still)) + 1])) > live.cfg.turn_threshold


def test_wheel_speed_guard_names_a_jump_in_position_or_heading(fleet):
    scn, _, _, _ = fleet
    dt, robot = scn.sample_time, scn.robot
    t = np.arange(10) * dt
    line = np.column_stack([0.1 * t, np.zeros_like(t)])
    assert wheel_speed_problem(line, np.zeros(10), 0.0, dt, robot) is None
    jump = line.copy()
    jump[5:, 0] += 0.2  # 0.21 m in one sample: 2.1 m/s
    why = wheel_speed_problem(jump, np.zeros(10), 3.0, dt, robot)
    assert why is not None and "a step of 0.210 m" in why and "at 3.4 s" in why
    # a new direction without its turn in place: a heading jump of 2.09 rad in one sample
    bend = line.copy()
    bend[5:] = line[4] + np.column_stack([0.01 * np.cos(2.09) * np.arange(1, 6), 0.01 * np.sin(2.09) * np.arange(1, 6)])
    why = wheel_speed_problem(bend, np.zeros(10), 0.0, dt, robot)
    assert why is not None and "a jump in heading" in why and "beyond the 1 m/s wheel-speed limit" in why
    # the same corner with its turn in place is fine
    turned = np.vstack([line[:5], np.repeat(line[4:5], 20, axis=0), bend[5:]])
    yaw = np.concatenate([np.zeros(5), np.linspace(0.0, 2.09, 20), np.full(5, 2.09)])
    assert wheel_speed_problem(turned, yaw, 0.0, dt, robot) is None


def test_replan_refuses_a_reference_the_robot_cannot_follow(fleet, monkeypatch):
    """The guard in the re-planning: a stop that jumps (here made to) makes the goal refused with the reason."""
    scn, table, live, t0 = fleet

    def jumping_stop(track, t_s, dt, ramp_time, **kw):
        p = track.position(t_s)
        return Track(np.array([t_s, t_s + dt]), np.array([p, p + [0.3, 0.0]]), np.zeros(2))

    monkeypatch.setattr(replan_module, "stop_along", jumping_stop)
    with pytest.raises(PlanningError, match="beyond the 1 m/s wheel-speed limit"):
        live.replan(table, "robot2", (4.5, 4.5), t0 + 2.0)


def test_a_stop_of_a_track_already_stopping_ends_where_it_rests_not_round_its_next_corner():
    """A goal preempting a goal 0.1 s old (``bringup --serve --tasks``: a task sent just after a goal of mrnav-goal):
    the robot was in the smooth stop of the first re-plan, which rests and then turns in place onto a leg in
    another direction. The second stop's ramp ran on past that rest, round the corner at speed: a heading jump of
    0.56 rad in one sample (0.67 m/s at a wheel, the robot spun), or the goal refused for 1.007 m/s."""
    from dataclasses import replace

    scn = load_scenario(CONFIG / "paper_three_robots.yaml")
    parked = replace(scn, robots=tuple(replace(r, goal=r.start) for r in scn.robots))
    p = plan(parked, seed=0)
    table = FleetTable({r.name: Track(np.asarray(r.reference.t, float), r.reference.xy,
                                      np.asarray(r.reference.yaw, float)) for r in p.robots})
    live = LivePlanner(scn, PlannerConfig(), seed=0)
    dt, robot = scn.sample_time, scn.robot
    for goal, t_s in (((3.0, 2.0), 0.7), ((1.5, 3.0), 13.1)):
        table.tracks["robot1"] = live.replan(table, "robot1", goal, t_s, heading_at(table.tracks["robot1"], t_s)).track
    first_stop = table.tracks["robot1"]
    stop = live.stop(table, "robot1", 13.2)  # (the preempting goal's start, and a cancel's)
    rest = stop.xy[-1]
    assert np.allclose(rest, first_stop.position(stop.end), atol=1e-9)  # where the first stop rests
    _, speeds = _controller_reference(stop, 13.0, dt, robot)
    assert np.max(np.abs(speeds)) <= 0.16, np.max(np.abs(speeds))  # 0.15 m/s on a straight line, no spin
    got = live.replan(table, "robot1", (6.0, 1.0), 13.2, heading_at(first_stop, 13.2))
    poses, speeds = _controller_reference(got.track, 13.0, dt, robot)
    assert np.max(np.abs(speeds)) <= 0.25, np.max(np.abs(speeds))  # the plan's own 0.24 m/s on its curves
