"""The fleet plan's last pass (fleet/one_by_one.py): late robots placed again alone, never a worse plan.

Core tests (no ROS): generated fleets of straight-line robots in an open room (the neighbourhood search's
rooms), coordinated by the prioritised planner, then passed over; every plan is checked with the exact
between-samples separation test, pair by pair. And the whole planner on a generated room with and without it.
"""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import neighbourhood, one_by_one
from mrnav_planner.fleet.coordination import Coordinator, Placed, Settings, option_of
from test_neighbourhood import DISTANCE, DT, _coordinator, _room, _separated_pairwise


@pytest.mark.parametrize("seed", [1, 2, 3, 5])
def test_the_last_pass_never_returns_a_worse_plan_and_keeps_every_pair_apart(seed):
    first = _room(seed, 10)
    coord = _coordinator(first)
    placed, _order, _ = coord.run(list(range(len(first))))
    before = neighbourhood.fleet_cost(placed)
    res = one_by_one.improve(coord, placed, rounds=1, search_late=10.0)
    after = neighbourhood.fleet_cost(res.placed)
    assert res.before == before and res.after == after
    assert after[0] <= before[0] and after[1] <= before[1], "a worse plan was returned"
    assert (after != before) == (res.kept > 0)
    assert res.placements <= len(first)  # rounds = 1: one placement per robot at most, in all
    assert _separated_pairwise(res.placed)  # every pair, exact between samples
    for p, o in zip(res.placed, first):  # each robot still from its start to its goal, never below its solo time
        assert np.allclose(p.xy[0], o.solo_xy[0]) and np.allclose(p.xy[-1], o.solo_xy[-1])
        assert len(p.xy) >= len(o.solo_xy)
    # deterministic, and the coordinator's settings and rule are given back
    assert coord.cfg.search_late == 0.0 and coord.meeting is False
    again = one_by_one.improve(_coordinator(first), placed, rounds=1, search_late=10.0)
    assert all(np.array_equal(a.xy, b.xy) for a, b in zip(res.placed, again.placed))


def test_a_wait_that_outlived_its_reason_is_dropped():
    # Robot 1 waits 3 s at its start in the plan, though nothing is in its way (as when the robot it waited
    # for was placed again elsewhere): placed again alone, it leaves at once and arrives at its solo time.
    first = _room(4, 3)
    coord = _coordinator(first)
    placed, _order, _ = coord.run([0, 1, 2])
    xy = placed[1].xy
    waiting = Placed(np.vstack([np.repeat(xy[:1], 30, axis=0), xy]), np.concatenate([np.repeat(placed[1].yaw[:1], 30),
                     placed[1].yaw]), placed[1].option, placed[1].waited + 30)
    plan = [placed[0], waiting, placed[2]]
    assert _separated_pairwise(plan)
    res = one_by_one.improve(coord, plan, rounds=1, search_late=10.0)
    assert res.kept >= 1
    assert len(res.placed[1].xy) == len(placed[1].xy)  # the 3 s are gone
    assert res.after[1] <= res.before[1] - 30
    assert _separated_pairwise(res.placed)


def test_no_rounds_no_pass():
    first = _room(1, 6)
    coord = _coordinator(first)
    placed, _order, _ = coord.run(list(range(len(first))))
    res = one_by_one.improve(coord, placed, rounds=0, search_late=10.0)
    assert res.placements == 0 and res.kept == 0
    assert all(a is b for a, b in zip(res.placed, placed))


def _crossing():
    """Two robots whose straight lines cross at the same time: the second placed waits for the first."""
    from mrnav_sim.model.kinematics import RobotParams
    from mrnav_planner.path import smoothing
    from mrnav_planner.path.timing import time_curve

    first = []
    for a, b in (((0.5, 3.0), (5.5, 3.0)), ((3.0, 0.5), (3.0, 5.5))):
        timed = time_curve(smoothing.polyline_curve(np.array([a, b], dtype=float)), DT, 0.15, RobotParams())
        first.append(option_of(timed.xy, timed.yaw, timed.speed))
    return first


@pytest.mark.parametrize("search_late, searched", [(0.5, True), (1000.0, False)])
def test_a_robot_more_than_search_late_late_also_tries_searched_detours(search_late, searched):
    first = _crossing()
    asked: list = []

    def detour(i, via, discs, search=True):
        asked.append((i, bool(search)))
        return None, False

    cfg = Settings(distance=DISTANCE, dt=DT, max_acceleration=0.25, max_wait=600.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=4)
    coord = Coordinator(first, detour, cfg)
    placed, _order, _ = coord.run([0, 1])
    late = (len(placed[1].xy) - len(first[1].solo_xy)) * DT
    assert late > 0.5, "the second robot does not wait: the test shows nothing"
    asked.clear()
    one_by_one.improve(coord, placed, rounds=1, search_late=search_late)
    assert asked and all(i == 1 for i, _s in asked)  # only the late robot is placed again
    assert any(s for _i, s in asked) == searched
    assert coord.cfg is cfg  # the settings are given back


def test_the_last_pass_is_validated_and_on_by_default():
    assert PlannerConfig().one_by_one_rounds >= 1
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="one_by_one_rounds"):
            PlannerConfig(one_by_one_rounds=bad)


def test_the_planner_keeps_the_last_pass_only_when_it_is_better_and_it_keeps_every_property():
    # The whole planner on a generated 10-robot room whose last pass shortens the plan, with and without it.
    from mrnav_sim.model.scenario import parse_scenario
    from mrnav_planner.planner import plan
    from mrnav_planner.randmaps import random_document
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(random_document(34, size=6.0, robots=10, obstacles=4))
    plain = plan(scn, seed=34, config=PlannerConfig(one_by_one_rounds=0))
    passed = plan(scn, seed=34)
    check_fleet(scn, passed)

    def cost(p):
        return max(r.reference.t[-1] for r in p.robots), sum(r.reference.t[-1] for r in p.robots)

    assert cost(passed) != cost(plain), "the last pass changed nothing: the test shows nothing"
    assert cost(passed)[0] <= cost(plain)[0] + 1e-9 and cost(passed)[1] <= cost(plain)[1] + 1e-9
    assert any("placed again alone" in n for n in passed.notes)
    assert not any("placed again alone" in n for n in plain.notes)


def test_a_placement_asked_to_arrive_before_a_time_gives_an_earlier_motion_or_none():
    # Coordinator.place(..., before=b), as the last pass asks it: a motion arriving before b, or Blocked; and
    # at once (nothing tuned) when another robot comes near the goal at b or later.
    first = _crossing()
    tuned: list = []
    cfg = Settings(distance=DISTANCE, dt=DT, max_acceleration=0.25, max_wait=600.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=4)
    coord = Coordinator(first, lambda i, via, discs, search=True: (None, False), cfg)
    placed, _order, _ = coord.run([0, 1])
    others = [placed[0].xy]
    goals = np.array([placed[0].xy[-1]])
    free = coord.place(1, others, goals)
    arrival = len(free.xy) - 1
    assert arrival > len(first[1].solo_xy) - 1  # it waits: the test shows something
    assert np.array_equal(coord.place(1, others, goals, before=arrival + 1).xy, free.xy)
    real = coord._tune
    coord._tune = lambda *a, **k: tuned.append(1) or real(*a, **k)
    assert not isinstance(coord.place(1, others, goals, before=arrival), Placed)  # none arrives earlier
    tuned.clear()
    parked = [np.vstack([placed[0].xy, np.repeat(first[1].solo_xy[-1:] + [0.0, 0.2], 400, axis=0)])]
    assert not isinstance(coord.place(1, parked, np.array([parked[0][-1]]), before=arrival), Placed)
    assert not tuned  # another robot is at its goal until after ``before``: nothing was tuned


def test_a_late_robot_gets_every_detour_tuned_until_one_arrives_in_time(monkeypatch):
    # A 1.3 m corridor: robot park stops in its middle while two robots pass it and two come the other way. Its
    # way past them is a via point above its goal, the 13th candidate its placement tunes: more than max_detours
    # (8). Placed again alone by the last pass (asked to arrive before its present arrival), it must get that
    # detour: the pass tunes every candidate until one arrives in time (it had stopped after 8: park then stood
    # 0.13 m from its goal for 60 s, 23 s of them after every other robot had arrived).
    from mrnav_sim.model.scenario import parse_scenario
    from mrnav_planner.planner import plan
    from test_fleet_coordination import check_fleet

    walls = [{"type": "rectangle", "min": [1.5, 0.0], "max": [10.5, 1.0]},
             {"type": "rectangle", "min": [1.5, 2.3], "max": [10.5, 3.3]}]
    robots = [{"name": "park", "start": [0.6, 1.65], "goal": [6.0, 1.65]},
              {"name": "pass1", "start": [0.6, 0.6], "goal": [11.4, 1.65]},
              {"name": "pass2", "start": [0.6, 2.7], "goal": [11.4, 2.7]},
              {"name": "oncoming1", "start": [11.4, 0.6], "goal": [0.6, 2.0]},
              {"name": "oncoming2", "start": [11.4, 2.2], "goal": [0.6, 1.2]}]
    scn = parse_scenario({"name": "corridor-park-middle", "workspace": {"xmin": 0, "ymin": 0, "xmax": 12, "ymax": 3.3},
                          "sample_time": 0.1, "clearance": 0.05, "nominal_speed": 0.15, "obstacles": walls,
                          "robots": robots,
                          "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0}})
    seen = {}
    real = one_by_one.improve

    def improve(coord, placed, rounds, search_late):
        got = real(coord, placed, rounds, search_late)
        seen.update(coord=coord, placed=got.placed)
        return got

    monkeypatch.setattr(one_by_one, "improve", improve)
    p = plan(scn)
    check_fleet(scn, p)
    coord, placed = seen["coord"], seen["placed"]
    others = [q.xy for q in placed[1:]]
    alone = coord.place(0, others, np.array([xy[-1] for xy in others]))  # afresh, no bound, no cap
    assert isinstance(alone, Placed)
    assert len(placed[0].xy) - 1 <= len(alone.xy) - 1, "the pass left park later than placing it afresh"
    ends = [r.reference.t[-1] for r in p.robots]
    assert ends[0] < max(ends[1:]), "park still arrives after everyone has passed"


def test_a_plan_whose_time_limit_runs_out_while_it_is_improved_is_kept_and_says_so(monkeypatch):
    # coordination_time_limit is a wall-clock guard: past it the passes still to run stop and the plan in hand is
    # kept, so a loaded machine can give another plan; the plan's notes must say so. The clock jumps past the limit
    # as the last pass begins (the same room as above, whose last pass shortens the plan).
    import time

    from mrnav_sim.model.scenario import parse_scenario
    from mrnav_planner.fleet import space_time
    from mrnav_planner.planner import plan
    from mrnav_planner.randmaps import random_document
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(random_document(34, size=6.0, robots=10, obstacles=4))
    on_time = plan(scn, seed=34)
    assert not any("coordination_time_limit" in n for n in on_time.notes), on_time.notes
    real, jump = time.monotonic, [0.0]
    monkeypatch.setattr(time, "monotonic", lambda: real() + jump[0])
    finish = space_time._finish

    def late_finish(coord, placed, notes, cfg):
        jump[0] = 1e6  # [s] past any deadline
        return finish(coord, placed, notes, cfg)

    monkeypatch.setattr(space_time, "_finish", late_finish)
    cut = plan(scn, seed=34)
    check_fleet(scn, cut)
    assert any(n.startswith("coordination_time_limit reached while the plan was being improved") for n in cut.notes)
    assert not any("placed again alone" in n for n in cut.notes), "the last pass ran past the limit"
    assert any("placed again alone" in n for n in on_time.notes)
