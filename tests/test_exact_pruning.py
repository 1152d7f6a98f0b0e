"""The planner's pruned geometry gives exactly what testing every pair gives (no ROS).

The clearance check, the segment test and the quarter-orbit search skip work that cannot change
their answer (bounding circles, inner orbits first); these tests compare them with the unpruned
computation on seeded random inputs, so a pruning that drops a pair that matters fails here.
"""
from __future__ import annotations

import copy
import re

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
            with pytest.raises(quarter_orbits.NoPathError, match=re.escape(str(exc))):  # (the same words)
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


@pytest.mark.parametrize("seed", [4, 5])
def test_exact_clearance_of_dense_references_among_discs_equals_every_pair(seed):
    # Like a detour's reference: samples 2 to 30 cm apart (stops included) past the room's obstacles
    # and robots parked at their goals (discs), some grazing or crossing them; the segments are measured
    # only next to the closest samples, the answer must stay the minimum over every pair.
    from mrnav_sim.model.geometry import Circle

    scn = random_scenario(seed, 10.0, 2, 10)
    rng = np.random.default_rng(seed)
    discs = [Circle(center=tuple(rng.uniform(0.5, 9.5, 2)), radius=0.2) for _ in range(30)]
    obstacles = list(scn.obstacles) + discs
    near = 0
    for _ in range(40):
        n = int(rng.integers(50, 600))
        heading = np.cumsum(rng.normal(0.0, 0.08, n))
        step = rng.uniform(0.02, 0.3) * (rng.random(n) > 0.1)
        path = np.clip(np.cumsum(np.column_stack([np.cos(heading), np.sin(heading)]) * step[:, None], axis=0)
                       + rng.uniform(1, 9, 2), 0.01, 9.99)
        brute = min(float(np.min(wall_distance(scn.workspace.bounds, path))),
                    float(np.min(min_signed_distance(obstacles, path))),
                    float(np.min(min_segment_distance(obstacles, path[:-1], path[1:]))))
        assert exact_clearance(path, scn.workspace.bounds, obstacles) == brute
        near += brute < 0.05
    assert near >= 10, "most paths must come close to an obstacle (where the segments decide) to mean much"
    # a segment passing one disc closer than its ends while a vertex elsewhere is closer than those ends:
    # the segment decides, though both its ends are farther than the closest vertex
    for _ in range(20):
        ang, spacing, r = rng.uniform(0, 2 * np.pi), rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.3)
        u, n = np.array([np.cos(ang), np.sin(ang)]), np.array([-np.sin(ang), np.cos(ang)])
        origin = np.array([5.0, 5.0]) - 4 * spacing * u
        path = origin + np.arange(9)[:, None] * spacing * u
        gap_seg, gap_vert = rng.uniform(0.01, 0.05), rng.uniform(0.06, 0.09)
        b = Circle(center=tuple(origin + 2.5 * spacing * u + (r + gap_seg) * n), radius=r)
        a = Circle(center=tuple(origin + 6 * spacing * u - (r + gap_vert) * n), radius=r)
        got = exact_clearance(path, (0.0, 0.0, 10.0, 10.0), [a, b])
        assert got == float(np.min(min_segment_distance([a, b], path[:-1], path[1:])))
        assert got == pytest.approx(gap_seg, abs=1e-12) and gap_seg < float(np.min(min_signed_distance([a, b], path)))


def test_models_with_discs_kept_from_earlier_requests_equal_models_built_from_nothing():
    # with_discs keeps each disc's polygon and normals for later requests; the model it gives (and the
    # model of the added discs alone) must be the one built from the same polygons with nothing kept.
    scn = random_scenario(6, 10.0, 2, 10)
    rng = np.random.default_rng(6)
    base = _model(scn)
    pool = rng.uniform(0.5, 9.5, (25, 2))  # robots' goals: the discs come from a few places
    for _ in range(6):
        centres = pool[rng.choice(len(pool), int(rng.integers(1, 20)), replace=False)]
        got = base.with_discs(centres, 0.45)
        fresh = SafeModel._from_polygons(base.box, list(got.polygons), base.inflation)
        alone = SafeModel._from_polygons(base.box, list(got.polygons[len(base.polygons):]), base.inflation,
                                         corners=False)
        for model, plain in ((got, fresh), (got.extension()[1], alone)):
            for name in ("normals", "offsets", "verts", "corners", "_nx", "_ny", "_vx", "_vy", "_centres", "_radii"):
                assert np.array_equal(getattr(model, name), getattr(plain, name)), name
    assert len(base.__dict__["_disc_rows"]) <= len(pool)
