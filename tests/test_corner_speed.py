"""Tight turns driven slower: the solo timing's speed cap (path/corner_speed.py) and the velocity tuning that keeps it.

Core tests (no ROS). A detour through a via point makes a hairpin that, at the nominal speed, changes a wheel speed
by about 0.27 m/s in one 0.1 s sample; the timing must bring every change within the limit, keep the rest of the
timing, stay within the acceleration limit, and a velocity-tuned timing along the same path must keep the cap.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.kinematics import RobotParams
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet.velocity_tuning import Stations, Tuned, levels_for, tune
from mrnav_planner.path import smoothing
from mrnav_planner.path.corner_speed import reachable_cap, retime, slow_corners, wheel_steps
from mrnav_planner.path.timing import time_curve

DT = 0.1
ROBOT = RobotParams(radius=0.15, wheel_radius=0.075, wheel_base=0.2, max_wheel_speed=1.0)
# a detour through the via point (6.902, 4.448) of a 25-robot room (bench/fleet_scenes.room(25, 10, 1), robot14)
HAIRPIN = np.array([[6.116, 0.339], [6.272, 3.696], [6.301, 3.84], [6.357, 3.976], [6.439, 4.098], [6.543, 4.202],
                    [6.902, 4.448], [6.455, 4.668], [6.344, 4.742], [6.25, 4.836], [6.176, 4.947], [6.125, 5.07],
                    [6.099, 5.2], [6.099, 5.334], [6.125, 5.464], [6.176, 5.587], [6.25, 5.698], [9.573, 9.542]])
STEP = PlannerConfig().max_wheel_acceleration * DT


def _arrival_times(s: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Times [s] at which the timing ``s`` (every DT) first reaches the arc lengths ``at``."""
    return np.interp(at, s, np.arange(len(s)) * DT)


@pytest.mark.parametrize("seed", range(5))
def test_the_reachable_cap_is_the_forward_and_backward_pass(seed):
    rng = np.random.default_rng(seed)
    s = np.cumsum(rng.uniform(0.001, 0.01, 400))
    cap = np.where(rng.random(400) < 0.05, rng.uniform(0.01, 0.1, 400), 0.15)
    got = reachable_cap(s, cap, 0.2)
    v = cap.copy()  # the textbook two passes
    for j in range(1, len(s)):
        v[j] = min(v[j], math.sqrt(v[j - 1] ** 2 + 0.4 * (s[j] - s[j - 1])))
    for j in range(len(s) - 2, -1, -1):
        v[j] = min(v[j], math.sqrt(v[j + 1] ** 2 + 0.4 * (s[j + 1] - s[j])))
    assert np.allclose(got, v, rtol=0, atol=1e-12)
    assert np.all(got <= cap + 1e-12)


def test_a_hairpin_is_driven_slower_until_no_wheel_speed_steps_beyond_the_limit():
    curve = smoothing.spline_curve(HAIRPIN, 0.25)
    plain = time_curve(curve, DT, 0.15, ROBOT, 1.0)
    before = wheel_steps(plain.xy, DT, ROBOT, float(plain.yaw[0]))
    assert before.max() > 4 * STEP  # (0.27 m/s in one sample at the nominal speed)
    slowed = time_curve(curve, DT, 0.15, ROBOT, 1.0, max_wheel_step=STEP)
    after = wheel_steps(slowed.xy, DT, ROBOT, float(slowed.yaw[0]))
    assert after.max() <= STEP
    assert slowed.speed_cap is not None and plain.speed_cap is None
    # the same path from the same start to the same goal, later, never ahead of the plain timing
    assert np.allclose(slowed.xy[[0, -1]], plain.xy[[0, -1]])
    assert len(slowed.s) > len(plain.s)
    at = np.linspace(0.0, curve.length, 400)[1:]
    assert np.all(_arrival_times(slowed.s, at) >= _arrival_times(plain.s, at) - 1e-9)
    # speed changes within the planner's acceleration limit, the wheels within theirs
    v = np.diff(slowed.s) / DT
    assert np.max(np.abs(np.diff(v))) / DT <= PlannerConfig().max_acceleration
    assert slowed.peak_wheel_speed <= ROBOT.max_wheel_speed
    # only the corner is slower: the first 3 m keep their timing
    head = at[at < 3.0]
    assert np.allclose(_arrival_times(slowed.s, head), _arrival_times(plain.s, head), atol=0.05)


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.02])
def test_a_slowed_hairpin_changes_speed_no_faster_than_its_ramps_at_any_sample_time(dt):
    """The slow-downs change speed at constant acceleration within each 5 mm piece of the cap's grid: at a few cm/s
    a piece lasts several samples, and a constant speed per piece put each step into one sample (0.255 m/s^2 at
    T = 0.05 s, 0.468 at 0.02, against ramps of pi v / (2 ramp_time) = 0.236)."""
    curve = smoothing.spline_curve(HAIRPIN, 0.25)
    ramp = math.pi * 0.15 / 2.0
    slowed = time_curve(curve, dt, 0.15, ROBOT, 1.0, max_wheel_step=PlannerConfig().max_wheel_acceleration * dt)
    assert slowed.speed_cap is not None
    v = np.diff(slowed.s) / dt
    assert v[5:-5].min() < 0.4 * 0.15  # the hairpin is driven at a few cm/s
    assert np.max(np.abs(np.diff(v))) / dt <= ramp * 1.001
    assert slowed.s[0] == 0.0 and slowed.s[-1] == pytest.approx(curve.length) and np.all(np.diff(slowed.s) >= 0)


def test_a_gentle_curve_keeps_its_timing_exactly():
    arc = np.column_stack([np.cos(np.linspace(0, 1.5, 40)), np.sin(np.linspace(0, 1.5, 40))]) * 2.0
    curve = smoothing.spline_curve(arc, 0.25)
    plain = time_curve(curve, DT, 0.15, ROBOT, 1.0)
    capped = time_curve(curve, DT, 0.15, ROBOT, 1.0, max_wheel_step=STEP)
    assert capped.speed_cap is None
    assert np.array_equal(capped.s, plain.s) and np.array_equal(capped.xy, plain.xy)


def test_a_polyline_vertex_is_not_slowed_for_nothing():
    """A polyline turns at a vertex within one sample at any speed: the cap stops once slower does not help."""
    curve = smoothing.polyline_curve(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    plain = time_curve(curve, DT, 0.15, ROBOT, 1.0)
    s, worst, cap = slow_corners(curve, plain.s, DT, ROBOT, STEP, 0.2, 0.0)
    assert worst > STEP  # (no speed helps)
    assert len(s) - len(plain.s) < 200  # it gave up at the floor, not after crawling for minutes


def test_retime_without_a_binding_cap_keeps_the_samples():
    curve = smoothing.polyline_curve(np.array([[0.0, 0.0], [2.0, 0.0]]))
    plain = time_curve(curve, DT, 0.15, ROBOT, 1.0)
    grid = np.linspace(0.0, 2.0, 401)
    again = retime(plain.s, DT, grid, np.full(401, 0.5), 0.2)
    assert len(again) == len(plain.s) and np.allclose(again, plain.s, atol=1e-9)


def _hairpin_cap():
    """The hairpin's solo timing (0.15 m/s, slowed at its turn), the polyline of its samples and its speed cap along
    that polyline (arc lengths at the samples' chord lengths [m], speeds [m/s]), as the coordinator builds it."""
    curve = smoothing.spline_curve(HAIRPIN, 0.25)
    solo = time_curve(curve, DT, 0.15, ROBOT, 1.0, max_wheel_step=STEP)
    grid, speeds = solo.speed_cap
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(solo.xy, axis=0).T))])
    return solo, smoothing.polyline_curve(solo.xy), (chord, np.interp(solo.s, grid, speeds))


def test_a_velocity_tuned_timing_keeps_the_solo_timings_speed_cap():
    """A robot that must wait for another passes the hairpin no faster than the solo timing's cap allows."""
    solo, poly, cap = _hairpin_cap()
    m = levels_for(0.15, DT, 0.25)
    free = Stations(poly, 0.15, DT, m)
    capped = Stations(poly, 0.15, DT, m, cap=cap)
    assert free.max_level is None and capped.max_level is not None and capped.max_level.min() < m
    # another robot crosses the first leg at 1.5 m while this one would be there: it must slow down or wait
    other = np.column_stack([np.full(300, 6.2 - 1.0), np.full(300, 1.8)]) + \
        np.column_stack([np.linspace(0.0, 2.0, 300), np.zeros(300)])
    got, plain = tune(capped, [other], 0.36, 2000), tune(free, [other], 0.36, 2000)
    assert isinstance(got, Tuned) and isinstance(plain, Tuned)
    assert got.waited > 0
    assert got.arrival >= plain.arrival
    # every sample's speed within the cap at the station it reaches (one level of rounding: ds / T)
    idx = np.array([int(np.argmin(np.hypot(*(capped.xy - p).T))) for p in got.xy])
    speed = np.hypot(*np.diff(got.xy, axis=0).T) / DT
    allowed = capped.max_level[idx[1:]] * capped.ds / DT
    assert np.all(speed <= allowed + 1e-6)
    steps = wheel_steps(got.xy, DT, ROBOT, float(got.yaw[0]))
    plain_steps = wheel_steps(plain.xy, DT, ROBOT, float(plain.yaw[0]))
    assert steps.max() < 0.5 * plain_steps.max()


def test_the_last_re_timing_drives_a_capped_path_at_the_top_level_where_nothing_is_capped():
    """The solo timing's cruise is a hair below the nominal speed (its samples fit the path's length), and the cap
    holds it wherever nothing is slowed: tuned along it, the whole path runs a level lower (0.125 instead of
    0.15 m/s). With ``cruise_top`` (the last re-timing, :mod:`mrnav_planner.fleet.steady_speeds`) the top level is
    allowed there, as along a path without a cap, and the hairpin keeps its cap."""
    solo, poly, cap = _hairpin_cap()
    speeds = solo.speed_cap[1]
    assert 0.15 * 0.98 < speeds.max() < 0.15  # the cruise: just below the nominal speed
    m = levels_for(0.15, DT, 0.25)
    plain = Stations(poly, 0.15, DT, m, cap=cap)
    top = Stations(poly, 0.15, DT, m, cap=cap, cruise_top=True)
    assert np.all(plain.max_level < m), "a level lower everywhere"
    assert np.mean(top.max_level == m) > 0.8, "the straights at the top level"
    assert top.max_level.min() == plain.max_level.min() < m - 1  # the hairpin as slow as before
    slow, fast = tune(plain, [], 0.36, 2000), tune(top, [], 0.36, 2000)
    assert isinstance(slow, Tuned) and isinstance(fast, Tuned)
    assert fast.arrival <= len(solo.xy) + 1 < slow.arrival  # as fast as the solo timing, not 1/6 slower
    idx = np.array([int(np.argmin(np.hypot(*(top.xy - p).T))) for p in fast.xy])
    speed = np.hypot(*np.diff(fast.xy, axis=0).T) / DT
    assert np.all(speed <= top.max_level[idx[1:]] * top.ds / DT + 1e-6)  # within the cap where it binds


def test_the_corridor_with_a_bay_steps_into_it_within_the_wheel_acceleration_limit():
    """The shipped corridor: robot2 steps into the bay through a via point; uncapped its wheel speeds change by
    0.079 m/s in one sample there, capped by at most ``max_wheel_acceleration`` x T, a little later."""
    from pathlib import Path

    from mrnav_sim.model.scenario import load_scenario
    from mrnav_planner.fleet.coordination import first_conflict
    from mrnav_planner.planner import plan

    scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / "corridor_passing_bay.yaml")
    capped = plan(scn)
    loose = plan(scn, config=PlannerConfig(max_wheel_acceleration=0.0))
    step = PlannerConfig().max_wheel_acceleration * scn.sample_time
    assert max(r.peak_wheel_step for r in loose.robots) > 1.5 * step
    assert max(r.peak_wheel_step for r in capped.robots) <= step
    bay = capped.robot("robot2")
    assert any("detour via" in n for n in bay.notes)
    assert bay.reference.t[-1] > loose.robot("robot2").reference.t[-1]
    motions = []
    for r in capped.robots:  # still apart at every instant, exact between samples
        k0 = int(round(r.reference.t[0] / scn.sample_time))
        motions.append(np.vstack([np.repeat(r.reference.xy[:1], k0, axis=0), r.reference.xy]))
    need = 2 * scn.robot.radius + scn.clearance
    assert first_conflict(motions[0], motions[1:], need - 1e-9) is None


def test_a_robot_driven_at_its_wheel_limit_slows_down_on_its_curves_only():
    """At a nominal speed equal to the wheel-speed limit every curve's outer wheel would run too fast: the curves are
    driven slower, the straights at the nominal speed (the whole path slowed to 60 % took 31.5 s for this 17 m path
    with one bend, against 25.3 s now; with the planner's ramps a user's 17 m path took 34.7 s instead of 23.9 s)."""
    path = np.array([[1.0, 1.6], [8.0, 1.6], [10.0, 1.0], [18.0, 1.0]])  # one gentle bend past a pillar
    curve = smoothing.spline_curve(path, 0.25)
    from mrnav_sim.model.kinematics import reference_wheel_speeds

    timed = time_curve(curve, DT, ROBOT.max_wheel_speed, ROBOT, 3.0)  # the wheel-speed limit alone
    _, wheels = reference_wheel_speeds(timed.xy, DT, ROBOT, initial_yaw=float(timed.yaw[0]))
    assert np.abs(wheels).max() <= ROBOT.max_wheel_speed
    speed = np.diff(timed.s) / DT
    assert timed.speed == ROBOT.max_wheel_speed and speed.max() > 0.99 * ROBOT.max_wheel_speed
    # the straights at the nominal speed: all of them but the 1.5 m of each ramp (around the bend, about 6 to
    # 10.5 m, slower; 10.1 of the 17.1 m at full speed; none with the whole path slowed)
    at_full = np.diff(timed.s)[speed > 0.99 * ROBOT.max_wheel_speed].sum()
    assert at_full > 0.55 * curve.length, at_full
    uniform = time_curve(curve, DT, 0.6 * ROBOT.max_wheel_speed, ROBOT, 3.0)
    assert timed.duration < 0.8 * uniform.duration, (timed.duration, uniform.duration)
    # the velocity tuning keeps the cap: the solo timing carries it
    assert timed.speed_cap is not None and np.min(timed.speed_cap[1]) < 0.95 * ROBOT.max_wheel_speed
    # with tight turns driven slower too (the planner's timing): the bend slower still, the wheels within the
    # limit, the whole still far quicker than at 60 % of the speed
    both = time_curve(curve, DT, ROBOT.max_wheel_speed, ROBOT, 3.0, max_wheel_step=STEP)
    _, wheels = reference_wheel_speeds(both.xy, DT, ROBOT, initial_yaw=float(both.yaw[0]))
    # (the steps within 10 % of the limit: slow_corners returns its best timing, here 0.052 m/s)
    assert np.abs(wheels).max() <= ROBOT.max_wheel_speed and np.abs(np.diff(wheels, axis=0)).max() <= 1.1 * STEP
    before = time_curve(curve, DT, 0.6 * ROBOT.max_wheel_speed, ROBOT, 3.0, max_wheel_step=STEP)  # the old timing
    assert timed.duration <= both.duration < 0.85 * before.duration, (both.duration, before.duration)  # 25.3, 31.5 s
    assert np.all(both.speed_cap[1] <= np.interp(both.speed_cap[0], *timed.speed_cap) + 1e-12)  # both caps kept
