"""The planner's pruned geometry gives exactly what testing every pair gives (no ROS).

The clearance check, the segment test and the quarter-orbit search skip work that cannot change
their answer (bounding circles, inner orbits first); these tests compare them with the unpruned
computation on seeded random inputs, so a pruning that drops a pair that matters fails here.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from mrnav_sim.model.geometry import min_segment_distance, min_signed_distance, wall_distance
from mrnav_planner.config import PlannerConfig
from mrnav_planner.path import quarter_orbits
from mrnav_planner.path.clearance import SafeModel, exact_clearance
from mrnav_planner.randmaps import random_scenario


def _model(scn):
    cfg = PlannerConfig()
    return SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)


@pytest.mark.parametrize("seed,size,obstacles", [(1, 10.0, 12), (2, 30.0, 25)])
def test_exact_clearance_equals_every_pair_and_segment_test_equals_unpruned(seed, size, obstacles):
    scn = random_scenario(seed, size, 2, obstacles)
    rng = np.random.default_rng(seed)
    model = _model(scn)
    unpruned = copy.copy(model)
    unpruned._radii = np.full_like(model._radii, np.inf)  # every bounding circle overlaps every segment
    touching = 0
    for _ in range(60):
        n = int(rng.integers(2, 200))
        path = np.clip(np.cumsum(rng.normal(0.0, size / 150, (n, 2)), axis=0) + rng.uniform(0, size, 2),
                       0.01, size - 0.01)
        brute = min(float(np.min(wall_distance(scn.workspace.bounds, path))),
                    float(np.min(min_signed_distance(list(scn.obstacles), path))),
                    float(np.min(min_segment_distance(list(scn.obstacles), path[:-1], path[1:]))))
        assert exact_clearance(path, scn.workspace.bounds, scn.obstacles) == brute
        touching += brute <= 0.0
        a = rng.uniform(0, size, (300, 2))
        b = a + rng.normal(0.0, size / 8, (300, 2))
        assert np.array_equal(model.segments_free(a, b), unpruned.segments_free(a, b))
    assert 0 < touching < 60, "the random paths must both hit and miss obstacles for the test to mean much"


@pytest.mark.parametrize("seed", [3])
def test_cached_goal_trees_give_the_paths_of_a_fresh_search_and_they_are_free(seed):
    scn = random_scenario(seed, 10.0, 6, 12)
    model, rng = _model(scn), np.random.default_rng(seed)
    goal = np.asarray(scn.robots[0].goal, float)
    starts = [np.asarray(t.start, float) for t in scn.robots] + [rng.uniform(0.5, 9.5, 2) for _ in range(6)]
    found = 0
    for start in starts:
        try:
            cached = quarter_orbits.search(model, start, goal, 0.1)
        except quarter_orbits.NoPathError as exc:
            with pytest.raises(quarter_orbits.NoPathError, match=str(exc)[:30]):
                quarter_orbits.search(_model(scn), start, goal, 0.1)
            continue
        fresh = quarter_orbits.search(_model(scn), start, goal, 0.1)  # a new model: no cached tree
        assert np.array_equal(cached.path, fresh.path)
        assert np.array_equal(cached.path[0], start) and np.array_equal(cached.path[-1], goal)
        assert model.path_free(cached.path)
        found += cached.cells > 0
    assert found >= 3, "most starts need the cell search (no straight line), or the test means little"
    trees = model.__dict__["_qo_trees"]  # one per orbit step tried (the step is halved when no path is found)
    assert {key[:2] for key in trees} == {tuple(goal)} and len(trees) <= 2, "searches towards one goal share its trees"
