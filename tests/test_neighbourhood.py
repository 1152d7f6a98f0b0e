"""Large neighbourhood search on a fleet plan (fleet/neighbourhood.py): never worse, exactly separated.

Core tests (no ROS): generated fleets of straight-line robots in an open room, coordinated by the
prioritised planner (waits and speed changes only), then improved; every plan is checked with the
exact between-samples separation test, pair by pair.
"""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_sim.model.kinematics import RobotParams
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet.coordination import Coordinator, Settings, first_conflict, option_of
from mrnav_planner.fleet import neighbourhood
from mrnav_planner.path import smoothing
from mrnav_planner.path.timing import time_curve

DT = 0.1
DISTANCE = 0.35


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip(np.dot(p - a, b - a) / max(float(np.dot(b - a, b - a)), 1e-12), 0.0, 1.0)
    return float(np.hypot(*(p - (a + t * (b - a)))))


def _room(seed: int, n: int, size: float = 6.0) -> list:
    """``n`` straight-line options between seeded random starts and goals in an open ``size`` m square, no
    start or goal within 1.2 x DISTANCE of another robot's line (so any priority order can be placed: a robot
    may wait at its start, and parks off every other path)."""
    rng = np.random.default_rng(seed)
    ends: list = []
    while len(ends) < n:
        a, b = rng.uniform(0.3, size - 0.3, (2, 2))
        if np.hypot(*(b - a)) < 1.0:
            continue
        if all(min(_segment_distance(a, *e), _segment_distance(b, *e), _segment_distance(e[0], a, b),
                   _segment_distance(e[1], a, b)) >= 1.2 * DISTANCE for e in ends):
            ends.append((a, b))
    first = []
    for a, b in ends:
        timed = time_curve(smoothing.polyline_curve(np.array([a, b])), DT, 0.15, RobotParams())
        first.append(option_of(timed.xy, timed.yaw, timed.speed))
    return first


def _coordinator(first):
    cfg = Settings(distance=DISTANCE, dt=DT, max_acceleration=0.25, max_wait=600.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=4)
    return Coordinator(first, lambda i, via, discs, search=True: (None, False), cfg)


def _separated_pairwise(placed) -> bool:
    return all(first_conflict(placed[i].xy, [placed[j].xy], DISTANCE) is None
               for i in range(len(placed)) for j in range(i + 1, len(placed)))


@pytest.mark.parametrize("seed", [1, 3, 5, 6])
def test_neighbourhood_search_never_returns_a_worse_plan_and_keeps_every_pair_apart(seed):
    first = _room(seed, 10)
    coord = _coordinator(first)
    placed, order, _ = coord.run(list(range(len(first))))
    assert _separated_pairwise(placed)
    before = neighbourhood.fleet_cost(placed)
    res = neighbourhood.improve(coord, placed, rounds=16, size=5, seed=seed, patience=8, order=order)
    after = neighbourhood.fleet_cost(res.placed)
    assert res.before == before and res.after == after
    assert after[0] <= before[0] and after[1] <= before[1], "a worse plan was returned"
    assert (after != before) == (res.kept > 0)
    assert _separated_pairwise(res.placed)  # every pair, exact between samples, not just the changed ones
    for p, o in zip(res.placed, first):  # each robot still from its start to its goal, never below its solo time
        assert np.allclose(p.xy[0], o.solo_xy[0]) and np.allclose(p.xy[-1], o.solo_xy[-1])
        assert len(p.xy) >= len(o.solo_xy)
    # deterministic: the same plan, seed and counts give the same result
    again = neighbourhood.improve(_coordinator(first), placed, rounds=16, size=5, seed=seed, patience=8, order=order)
    assert all(np.array_equal(a.xy, b.xy) for a, b in zip(res.placed, again.placed))


def test_neighbourhood_search_shortens_a_plan_of_a_generated_room():
    # Over a few generated rooms, the search improves most plans (otherwise the tests above show nothing),
    # and an improved plan is strictly better by one count and not worse by the other.
    improved = 0
    for seed in (1, 2, 3):
        first = _room(seed, 10)
        coord = _coordinator(first)
        placed, order, _ = coord.run(list(range(len(first))))
        res = neighbourhood.improve(coord, placed, rounds=16, size=5, seed=seed, patience=8, order=order)
        improved += res.kept > 0
        if res.kept:
            assert neighbourhood.better(res.after, res.before)
    assert improved >= 2


def test_better_is_never_worse_by_either_count():
    assert neighbourhood.better((10, 100), (10, 101)) and neighbourhood.better((9, 101), (10, 101))
    assert not neighbourhood.better((9, 102), (10, 101)) and not neighbourhood.better((11, 90), (10, 101))
    assert not neighbourhood.better((10, 101), (10, 101))


def test_neighbourhood_parameters_are_validated():
    assert PlannerConfig().neighbourhood_rounds > 0 and PlannerConfig().neighbourhood_size > 1
    for name, bad in (("neighbourhood_rounds", -1), ("neighbourhood_size", 0), ("neighbourhood_patience", 1.5)):
        with pytest.raises(ValueError, match=name):
            PlannerConfig(**{name: bad})


def test_the_planner_keeps_a_searched_plan_only_when_it_is_better_and_it_keeps_every_property():
    # The whole planner on a generated 10-robot room, with and without the search: the searched plan
    # passes every check of a coordinated plan and is not worse by makespan nor by sum of arrivals.
    from mrnav_sim.model.scenario import parse_scenario
    from mrnav_planner.planner import plan
    from mrnav_planner.randmaps import random_document
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(random_document(26, size=6.0, robots=10, obstacles=4))
    plain = plan(scn, seed=26, config=PlannerConfig(neighbourhood_rounds=0))
    searched = plan(scn, seed=26)
    check_fleet(scn, searched)

    def cost(p):
        return max(r.reference.t[-1] for r in p.robots), sum(r.reference.t[-1] for r in p.robots)

    assert cost(searched) != cost(plain), "the search changed nothing: the test shows nothing"
    assert cost(searched)[0] <= cost(plain)[0] + 1e-9 and cost(searched)[1] <= cost(plain)[1] + 1e-9
    assert any("neighbourhood rounds" in n for n in searched.notes)
    assert not any("neighbourhood rounds" in n for n in plain.notes)
