"""The vectorised quarter-orbit cell graph is the plain one (no ROS).

The goal tree's build reads a cached, goal-independent layout, bounds all polygons in one batch,
shifts only the blocked cells that can become free and skips the segment test where clearance
bounds already prove a move free. Each test compares one of these with the plain computation
written out here (one polygon, one offset, one edge at a time), on seeded random maps, so a
shortcut that changes an answer fails.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_planner.config import PlannerConfig
from mrnav_planner.path import quarter_orbits as qo
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.randmaps import random_scenario


def _model(seed, size=10.0, obstacles=12):
    scn = random_scenario(seed, size, 2, obstacles)
    cfg = PlannerConfig()
    return scn, SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin,
                                cfg.polygon_sides)


def _plain_bound(model, p, reach):
    """clearance_bound one polygon at a time."""
    out = np.full(len(p), np.inf)
    for i in range(len(model.polygons)):
        c = model._centres[i]
        d = np.sqrt((p[:, 0] - c[0]) ** 2 + (p[:, 1] - c[1]) ** 2) - model._radii[i]
        near = d < reach
        out = np.minimum(out, np.where(near, np.inf, d))
        if near.any():
            q, n = p[near], model.normals[i]
            depth = np.min(model.offsets[i][None] - (q[:, :1] * n[None, :, 0] + q[:, 1:] * n[None, :, 1]), axis=1)
            out[near] = np.minimum(out[near], -depth)
    return out


def _plain_graph(goal, dr, rmax):
    """Node positions and the set of moves of orbits 1..K, built one orbit pair at a time."""
    k_max = int(math.ceil(rmax / dr))
    counts = [1] + [4 * max(1, math.ceil(0.5 * math.pi * k)) for k in range(1, k_max + 1)]
    first = np.concatenate([[0], np.cumsum(counts[1:])])
    pos, moves = [], set()
    for k in range(1, k_max + 1):
        n = counts[k]
        for w in range(n):
            th = (w + 0.5) * (2.0 * math.pi / n)
            pos.append(goal + k * dr * np.array([math.cos(th), math.sin(th)]))
            i = first[k - 1] + w
            moves.add((i, first[k - 1] + (w + 1) % n))
            if k < k_max:
                m = counts[k + 1]
                lo = math.floor(w * m / n) - 1
                hi = math.floor(((w + 1) * m - 1e-9) / n) + 1
                for j in range(lo, hi + 1):
                    moves.add((i, first[k] + j % m))
    return np.array(pos), moves


@pytest.mark.parametrize("seed", [1, 2])
def test_batched_clearance_bound_equals_one_polygon_at_a_time(seed):
    scn, model = _model(seed)
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.5, 10.5, (5000, 2))
    for reach in (0.0, 0.2, 1.0):
        assert np.array_equal(model.clearance_bound(p, reach, chunk=1234), _plain_bound(model, p, reach))
    inside = np.sum(model.clearance_bound(p, 0.2) < 0)
    assert 0 < inside < len(p), "points inside and outside the polygons, or the test means little"


@pytest.mark.parametrize("goal,rmax", [((0.3, 0.2), 1.3), ((5.0, 4.0), 3.05), ((2.0, 7.0), 6.0)])
def test_cached_layout_gives_the_nodes_and_moves_of_the_plain_decomposition(goal, rmax):
    goal = np.asarray(goal)
    qo._templates.clear()
    qo._template(90)  # a larger layout than any case needs: each reads a prefix of it
    pos, orbit, within, counts, nbr = qo._orbit_nodes(goal, 0.1, rmax)
    plain_pos, plain_moves = _plain_graph(goal, 0.1, rmax)
    assert np.allclose(pos, plain_pos, atol=1e-12, rtol=0)
    keep = np.arange(len(pos))
    moves = {tuple(m) for m in qo._kept_edges(keep, nbr).tolist()}
    assert moves == plain_moves
    # a subset of nodes keeps exactly the moves between them, renumbered
    sub = np.flatnonzero(np.random.default_rng(0).random(len(pos)) < 0.6)
    got = {(int(sub[a]), int(sub[b])) for a, b in qo._kept_edges(sub, nbr)}
    inside = set(sub.tolist())
    assert got == {(a, b) for a, b in plain_moves if a in inside and b in inside}


@pytest.mark.parametrize("seed", [1, 4])
def test_shifted_cells_and_proved_moves_match_the_plain_tests(seed):
    scn, model = _model(seed)
    goal = np.asarray(scn.robots[0].goal, float)
    dr = 0.1
    pos, orbit, within, counts, nbr = qo._orbit_nodes(goal, dr, 14.0)
    keep = np.flatnonzero(model.in_box(pos))
    pos, orbit = pos[keep], orbit[keep]
    lb = model.clearance_bound(pos, 2.0 * dr)
    shifted, new_lb = qo._shift_blocked(model, goal, pos, orbit, counts, lb, dr)
    # plain: every blocked cell tries its 8 points in order, the first strictly better one wins
    best_pos, best_lb = pos.copy(), lb.copy()
    blocked = np.flatnonzero(lb < -1e-9)
    for i in blocked:
        rel = pos[i] - goal
        r, th = math.hypot(*rel), math.atan2(rel[1], rel[0])
        dth = 2.0 * math.pi / counts[orbit[i]]
        for a in (-1, 0, 1):
            for b in (-1, 0, 1):
                if a == 0 and b == 0:
                    continue
                rr, tt = r + a * dr / 3.0, th + b * dth / 3.0
                cand = goal + np.array([rr * math.cos(tt), rr * math.sin(tt)])
                cl = model.clearance_bound(cand[None], 2.0 * dr)[0] if model.in_box(cand[None])[0] else -np.inf
                if cl > best_lb[i]:
                    best_pos[i], best_lb[i] = cand, cl
    free = new_lb >= -1e-9
    assert np.array_equal(free, best_lb >= -1e-9)
    assert np.allclose(shifted[free], best_pos[free], atol=1e-12, rtol=0)
    assert np.allclose(new_lb[free], best_lb[free], atol=1e-12, rtol=0)
    assert 0 < np.sum(free[blocked]) < len(blocked), "some blocked cells shift free, some stay blocked"
    e = qo._kept_edges(keep, nbr)
    e = e[free[e[:, 0]] & free[e[:, 1]]]
    ok, length = qo._free_edges(model, shifted, new_lb, e)
    assert np.array_equal(ok, model.segments_free(shifted[e[:, 0]], shifted[e[:, 1]]))
    assert np.array_equal(length, np.hypot(*(shifted[e[:, 0]] - shifted[e[:, 1]]).T))
    assert 0 < np.sum(~ok), "some moves must be blocked for the test to mean much"


def test_corners_of_a_model_with_discs_are_those_of_every_vertex_polygon_pair():
    scn, model = _model(5)
    rng = np.random.default_rng(5)
    with_discs = model.with_discs(rng.uniform(0.5, 9.5, (30, 2)), 0.35, 32)
    for m in (model, with_discs):
        allv = np.concatenate(m.polygons)
        owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(m.polygons)])
        depth = m.penetration(allv)  # (M, P): every vertex against every polygon
        depth[np.arange(len(allv)), owner] = -np.inf
        plain = allv[m.in_box(allv) & np.all(depth <= 1e-9, axis=1)]
        assert np.array_equal(m.corners, plain)
        assert 0 < len(plain) < len(allv), "some vertices are inside other polygons or the box edge"


@pytest.mark.parametrize("seed", [2, 7])
def test_cell_graph_with_discs_amended_from_the_base_graph_is_the_one_built_afresh(seed):
    # The paths round robots parked at their goals search a model with discs added: its cell graph is
    # the base model's (cached for that goal), amended near the discs. It must be the graph built from
    # scratch on the same polygons: the same nodes (shifted the same), free cells, paths and lengths.
    scn, model = _model(seed)
    rng = np.random.default_rng(seed)
    goal = np.asarray(scn.robots[0].goal, float)
    radius = 0.35 + model.inflation
    cfg = PlannerConfig()
    changed = 0
    for count in (1, 6, 25):
        discs = rng.uniform(0.5, 9.5, (count, 2))
        discs = discs[np.hypot(*(discs - goal).T) > 2.0 * radius]
        amended_model = model.with_discs(discs, radius, cfg.polygon_sides)
        plain_model = SafeModel._from_polygons(amended_model.box, amended_model.polygons, amended_model.inflation)
        assert plain_model.extension() is None and amended_model.extension()[0] is model
        for dr in (0.1, 0.05):
            base = qo.goal_tree(model, goal, dr)
            amended, plain = qo._build_tree(amended_model, goal, dr), qo._build_tree(plain_model, goal, dr)
            assert amended.layout is None and plain.layout is not None  # the amended one came from the base
            for name in ("pos", "free", "dist", "pred"):
                assert np.array_equal(getattr(amended, name), getattr(plain, name)), (count, dr, name)
            assert amended.enclosed == plain.enclosed
            changed += int(np.sum(base.free != plain.free)) + int(np.sum(base.dist != plain.dist) > 0)
    assert changed > 0, "the discs must change the graph for the test to mean much"
