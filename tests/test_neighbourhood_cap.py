"""Placements bounded by their try's cap (fleet/neighbourhood.py, Coordinator.place with ``cap``): the same answers.

A generated room is planned; every placement the neighbourhood search makes with a cap is made again
without it, on the very same inputs: whenever the uncapped answer arrives by the cap, the capped one is
that answer (the same motion, the same option); otherwise the capped call says OverCap or gives that
same answer (the try is lost either way).
"""
from __future__ import annotations

import numpy as np

from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.fleet import neighbourhood
from mrnav_planner.fleet.coordination import Coordinator, OverCap, Placed
from mrnav_planner.planner import plan
from mrnav_planner.randmaps import random_document


def test_a_capped_placement_is_the_uncapped_one_within_the_cap_and_over_cap_otherwise(monkeypatch):
    seen = {"within": 0, "over": 0, "said over": 0}
    real = Coordinator.place

    def both(self, i, others, goals, cap=None):
        got = real(self, i, others, goals, cap)
        if cap is None:
            return got
        state = (list(self._looked), self._used_goals, self.parked_skips)
        free = real(self, i, others, goals)  # the same call without the cap
        self._looked, self._used_goals, self.parked_skips = list(state[0]), state[1], state[2]
        if isinstance(free, Placed) and len(free.xy) - 1 <= cap:
            seen["within"] += 1
            assert isinstance(got, Placed) and np.array_equal(got.xy, free.xy) and np.array_equal(got.yaw, free.yaw)
            assert got.option.label == free.option.label and got.waited == free.waited
        else:
            seen["over"] += 1
            seen["said over"] += isinstance(got, OverCap)
            if not isinstance(got, OverCap):  # the uncapped answer itself (over the cap, or blocked)
                assert type(got) is type(free)
                if isinstance(free, Placed):
                    assert np.array_equal(got.xy, free.xy)
        return got

    monkeypatch.setattr(Coordinator, "place", both)
    caps = []
    real_cap = neighbourhood.arrival_cap
    monkeypatch.setattr(neighbourhood, "arrival_cap", lambda *a: caps.append(real_cap(*a)) or caps[-1])
    scn = parse_scenario(random_document(seed=3, size=10.0, robots=16, obstacles=8))
    plan(scn)
    assert caps, "the neighbourhood search placed no robot: the test shows nothing"
    assert seen["within"] and seen["said over"], seen


def test_the_arrival_cap_is_the_latest_arrival_that_keeps_a_try_better():
    # (bound, the other robots' arrivals, the cap): the makespan binds; the sum binds and the very same costs
    # would come back (not better); the sum binds and the makespan stays below the bound's
    for bound, others, want in (((100, 400), [90, 80, 60], 100), ((150, 400), [100, 80, 150], 69),
                                ((170, 400), [90, 80, 160], 70)):
        cap = neighbourhood.arrival_cap(bound, others)
        assert cap == want
        for a in range(cap - 2, cap + 3):  # better exactly up to the cap
            assert neighbourhood.better((max(others + [a]), sum(others) + a), bound) == (a <= cap)
    assert neighbourhood.arrival_cap((100, 400), [90, 80, 60], shorter=True) == 99  # a smaller makespan wanted
