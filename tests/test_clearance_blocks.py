"""The safe model with thousands of obstacles in bounded memory, with the same answers.

3000 small circles in a 50 m room needed a (96 000, 3000) array (2.15 GiB) for the polygon corners and more for the
segment tests: a MemoryError under an 8 GB cap. The corners' vertex-polygon pairs now come from a k-d tree, and the
point and segment tests take at most ``_PAIRS_AT_ONCE`` pairs at a time: checked here against the plain computation
(the corners) and against one block (the tests)."""

from __future__ import annotations

import numpy as np

from mrnav_sim.model.geometry import Circle, Polygon
from mrnav_planner.path import clearance
from mrnav_planner.path.clearance import SafeModel


def _obstacles(rng, n):
    out = []
    for _ in range(n):
        c = rng.uniform(1.0, 19.0, 2)
        if rng.random() < 0.5:
            out.append(Circle(center=(float(c[0]), float(c[1])), radius=float(rng.uniform(0.05, 0.6))))
        else:
            ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, 5))
            r = rng.uniform(0.2, 0.8, 5)
            out.append(Polygon(vertices=tuple((float(c[0] + a * np.cos(t)), float(c[1] + a * np.sin(t)))
                                              for a, t in zip(r, ang))))
    return out


def _dense_corners(model):
    """The corners as the model computed them before (one dense (V, P) distance array)."""
    polys = model.polygons
    allv = np.concatenate(polys)
    owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(polys)])
    keep = model.in_box(allv)
    gap = np.hypot(*(allv[:, None, :] - model._centres[None, :, :]).transpose(2, 0, 1))
    vi, pi = np.nonzero((gap <= model._radii[None] + 1e-6) & (owner[:, None] != np.arange(len(polys))[None]))
    n = model.normals[pi]
    depth = np.min(model.offsets[pi] - (allv[vi, 0, None] * n[..., 0] + allv[vi, 1, None] * n[..., 1]), axis=1)
    keep[vi[depth > 1e-9]] = False
    return allv[keep]


def test_the_corners_from_the_tree_are_those_of_the_dense_computation():
    rng = np.random.default_rng(3)
    for count in (1, 12, 150):
        model = SafeModel.build((0.0, 0.0, 20.0, 20.0), _obstacles(rng, count), 0.2)
        assert np.array_equal(model.corners, _dense_corners(model)), count


def test_point_and_segment_tests_in_blocks_answer_as_in_one(monkeypatch):
    rng = np.random.default_rng(4)
    model = SafeModel.build((0.0, 0.0, 20.0, 20.0), _obstacles(rng, 120), 0.2)
    a, b = rng.uniform(0.0, 20.0, (3000, 2)), rng.uniform(0.0, 20.0, (3000, 2))
    b = a + 0.3 * (b - a) / np.linalg.norm(b - a, axis=1)[:, None]  # short segments: some free, some not
    whole_points, whole_segments = model.points_free(a), model.segments_free(a, b)
    assert 0 < whole_points.sum() < len(a) and 0 < whole_segments.sum() < len(a)
    monkeypatch.setattr(clearance, "_PAIRS_AT_ONCE", 5000)  # a few dozen points or segments a block
    assert np.array_equal(model.points_free(a), whole_points)
    assert np.array_equal(model.segments_free(a, b), whole_segments)
