"""Speeds held steady: the steady read-back of a velocity tuning, and the fleet plan's last re-timing that uses it.

A robot behind a slower one used to catch it up at full acceleration, brake and catch it up again; the
steady read-back keeps about the slower robot's speed along the same feasible states, arriving with
the fastest timing (fleet/velocity_tuning.py ``_steady``). Once the plan is made, every slowed robot is
re-timed against the others' final motions (fleet/steady_speeds.py): earlier where a wait outlived its
reason, steadier where it arrives as early.
"""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import steady_speeds
from mrnav_planner.fleet.coordination import Placed, first_conflict
from mrnav_planner.fleet.steady_speeds import speed_variation
from mrnav_planner.fleet.velocity_tuning import Stations, Tuned, levels_for, tune
from mrnav_planner.path import smoothing
from mrnav_planner.planner import plan

from conftest import CONFIG

DT = 0.1
DISTANCE = 0.36  # [m] the sweep's distance (2 radii + clearance and a margin)


def _limits_kept(res: Tuned, speed: float, accel: float) -> None:
    v = np.hypot(*np.diff(res.xy, axis=0).T) / DT
    assert v.max() <= speed * (1 + 1e-9)
    assert np.abs(np.diff(v)).max() / DT <= accel * (1 + 1e-6)  # one speed level per sample


def _follower():
    """A 6 m straight path at 0.5 m/s, and a robot of 0.08 m/s on it 0.45 m ahead that drives on beyond its end."""
    curve = smoothing.spline_curve(np.array([[0.5, 1.0], [3.5, 1.0], [6.5, 1.0]]))
    t = np.arange(1200) * DT
    leader = np.column_stack([0.95 + 0.08 * t, np.full_like(t, 1.0)])
    return curve, leader


def test_behind_a_slow_robot_the_steady_read_back_holds_its_speed_and_arrives_with_the_fastest():
    curve, leader = _follower()
    speed, accel = 0.5, 0.25
    st = Stations(curve, speed, DT, levels_for(speed, DT, accel))
    fast = tune(st, [leader], DISTANCE, 3000)
    steady = tune(st, [leader], DISTANCE, 3000, hold=40)
    assert isinstance(fast, Tuned) and isinstance(steady, Tuned)
    assert steady.arrival == fast.arrival
    assert np.allclose(steady.xy[0], curve.xy[0]) and np.allclose(steady.xy[-1], curve.xy[-1])
    assert first_conflict(steady.xy, [leader], DISTANCE - 0.01) is None
    _limits_kept(steady, speed, accel)
    # the fastest timing swings round the leader's speed at the acceleration limit; the steady one keeps near it
    assert speed_variation(steady.xy, DT) < 0.5 * speed_variation(fast.xy, DT)
    v = np.hypot(*np.diff(steady.xy, axis=0).T) / DT
    following = v[200:600]  # behind the leader, well after catching it up
    assert following.max() - following.min() <= 2 * speed / st.levels + 1e-9  # two neighbouring levels at most
    fv = np.hypot(*np.diff(fast.xy, axis=0).T) / DT
    assert fv[200:600].max() - fv[200:600].min() > 2 * speed / st.levels + 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_steady_read_back_arrives_with_the_fastest_among_crossing_robots(seed):
    from test_fleet_coordination import random_crossers

    curve, others = random_crossers(seed)
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    fast = tune(st, others, DISTANCE, 800)
    for hold in (1, 10, 40):
        steady = tune(st, others, DISTANCE, 800, hold=hold)
        assert type(steady) is type(fast)
        if isinstance(fast, Tuned):
            assert steady.arrival == fast.arrival
            assert first_conflict(steady.xy, others, DISTANCE - 0.01) is None
            _limits_kept(steady, 0.15, 0.25)
            assert np.allclose(steady.xy[-1], curve.xy[-1])


def _mixed_speeds() -> dict:
    """A robot of 0.5 m/s behind one of 0.08 m/s through a 0.6 m corridor, a third coming the other way."""
    return yaml.safe_load((CONFIG / "mixed_speeds.yaml").read_text())


@pytest.mark.parametrize("seed", [1, 2, 3, 5])
def test_the_retiming_never_returns_a_worse_plan_and_keeps_every_pair_apart(seed):
    from mrnav_planner.fleet import neighbourhood
    from test_neighbourhood import _coordinator, _room, _separated_pairwise

    first = _room(seed, 10)
    coord = _coordinator(first)
    placed, _order, _ = coord.run(list(range(len(first))))
    res = steady_speeds.improve(coord, placed, 40)
    assert res.before == neighbourhood.fleet_cost(placed) and res.after == neighbourhood.fleet_cost(res.placed)
    assert res.after[0] <= res.before[0] and res.after[1] <= res.before[1], "a worse plan was returned"
    assert res.variation_after <= res.variation_before + 1e-9
    assert _separated_pairwise(res.placed)
    for p, q, o in zip(res.placed, placed, first):
        assert np.allclose(p.xy[0], o.solo_xy[0]) and np.allclose(p.xy[-1], o.solo_xy[-1])
        assert len(p.xy) <= len(q.xy)
        if q.xy is q.option.solo_xy:
            assert p is q  # a robot at its option's own timing is not re-timed
    assert steady_speeds.improve(coord, placed, 40, sweeps=0).kept == 0


def test_a_wait_that_outlived_its_reason_is_cut_by_the_retiming():
    # Robot 1 stands 3 s mid-path (as when the robot it waited for was placed again elsewhere): re-timed along the
    # same path against the others' final motions it drives on at once and arrives about 3 s earlier.
    from test_neighbourhood import _coordinator, _room, _separated_pairwise

    first = _room(4, 3)
    coord = _coordinator(first)
    placed, _order, _ = coord.run([0, 1, 2])
    xy, yaw, k = placed[1].xy, placed[1].yaw, len(placed[1].xy) // 2
    waiting = Placed(np.vstack([xy[:k], np.repeat(xy[k:k + 1], 30, axis=0), xy[k:]]),
                     np.concatenate([yaw[:k], np.repeat(yaw[k:k + 1], 30), yaw[k:]]), placed[1].option, 30)
    plan_ = [placed[0], waiting, placed[2]]
    assert _separated_pairwise(plan_)
    res = steady_speeds.improve(coord, plan_, 40)
    assert res.earlier >= 1 and res.after[1] <= res.before[1] - 25
    assert len(res.placed[1].xy) <= len(waiting.xy) - 25
    assert _separated_pairwise(res.placed)


def test_the_fleet_plan_holds_a_fast_robot_near_the_slow_ones_speed_and_never_arrives_later():
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(_mixed_speeds())
    off = plan(scn, config=PlannerConfig(retime_sweeps=0))
    on = plan(scn)
    check_fleet(scn, on)
    for a, b in zip(off.robots, on.robots):
        assert b.reference.t[-1] <= a.reference.t[-1] + 1e-9, b.name
    assert not any("re-timings" in n for n in off.notes)
    assert any("re-timings of slowed robots" in n and "speeds read back steady" in n for n in on.notes)
    fast_off, fast_on = (np.column_stack([p.robots[1].reference.x, p.robots[1].reference.y]) for p in (off, on))
    assert speed_variation(fast_on, DT) < 0.5 * speed_variation(fast_off, DT)
    # the slow robot drives at its own speed alone: untouched
    assert np.array_equal(off.robots[0].reference.xy, on.robots[0].reference.xy)


def test_speed_variation_counts_speeding_up_and_slowing_down():
    xy = np.column_stack([np.cumsum([0.0, 0.01, 0.02, 0.02, 0.0, 0.01]), np.zeros(6)])  # speeds 0.1 .2 .2 0 .1
    assert speed_variation(xy, DT) == pytest.approx(0.1 + 0.0 + 0.2 + 0.1)
    with pytest.raises(ValueError):
        PlannerConfig(steady_window=-1.0)
    with pytest.raises(ValueError):
        PlannerConfig(retime_sweeps=-1)


def test_a_robot_sent_behind_a_slower_one_at_run_time_holds_its_speed_too():
    from mrnav_planner.live.fleet_table import FleetTable, Track
    from mrnav_planner.live.replan import LivePlanner

    doc = _mixed_speeds()
    doc["robots"] = doc["robots"][:1] + [dict(doc["robots"][1], goal=[0.5, 3.5])]  # fast first drives off north
    scn = parse_scenario(doc)
    p = plan(scn)
    table = FleetTable({r.name: Track(r.reference.t, r.reference.xy) for r in p.robots})
    got = {w: LivePlanner(scn, PlannerConfig(steady_window=w), seed=0).replan(table, "fast", (9.0, 3.5), 1.0)
           for w in (0.0, 4.0)}
    assert got[4.0].arrival_s <= got[0.0].arrival_s + 1e-9
    after = [g.track.xy[g.track.t >= 1.0 - 1e-9] for g in (got[0.0], got[4.0])]
    assert speed_variation(after[1], DT) < 0.5 * speed_variation(after[0], DT)
    others = FleetTable(dict(table.tracks)).trajectories("fast", 1.0, DT, 5000)[1]
    assert first_conflict(after[1], others, 2 * scn.robot.radius + scn.clearance) is None
