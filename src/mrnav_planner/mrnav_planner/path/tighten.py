"""Tightening ("string pulling") of a collision-free polyline within its homotopy class.

This step is ours, not the paper's: PSO with a bounded number of iterations
leaves a path some per cent longer than the shortest one in its corridor, so
after PSO the path is pulled taut against the planner's inflated-obstacle
model (:class:`mrnav_planner.path.clearance.SafeModel`, convex polygons that
contain every obstacle inflated by radius + clearance + margin).

Method (local convex-hull string pulling): for each interior vertex B with
neighbours A and C, the shortest path from A to C that is homotopic to A-B-C
and avoids the obstacles is the boundary, on B's side, of the convex hull of
A, C and the obstacle material inside the triangle ABC. Because A-B-C does not
enter any obstacle, that material is bounded by obstacle corners inside the
triangle, so the chain is the hull of A, C and those corners (B itself left
out, so that a vertex that is not needed can disappear). The chain is
accepted only if it is shorter and the exact separating-axis test finds it
free; passes repeat until nothing changes. The result is a locally shortest
(taut) path that bends only at obstacle corners. It uses no global graph: it
never changes the corridor chosen by the quarter orbits and PSO.
"""
from __future__ import annotations

import numpy as np

from mrnav_planner.path.clearance import SafeModel

_TOL = 1e-9


def _hull_chain(a: np.ndarray, b: np.ndarray, c: np.ndarray, corners: np.ndarray) -> np.ndarray | None:
    """Chain (J, 2) from A to C (exclusive) around the corners in triangle ABC, or None if degenerate."""
    ac = c - a
    length = float(np.hypot(*ac))
    if length < 1e-12:
        return None
    u = ac / length
    nrm = np.array([-u[1], u[0]])
    wb = float(np.dot(b - a, nrm))
    if abs(wb) < 1e-12:
        return np.zeros((0, 2))
    if wb < 0:
        nrm = -nrm
    if len(corners):  # only corners near the triangle's bounding box can be inside it
        lo = np.minimum(np.minimum(a, b), c) - 1e-6
        hi = np.maximum(np.maximum(a, b), c) + 1e-6
        corners = corners[np.all((corners >= lo) & (corners <= hi), axis=1)]
    if len(corners):
        rel = corners - a
        s = rel @ u
        w = rel @ nrm
        # inside the closed triangle A, B, C (with tolerance), B itself excluded
        def side(p0, p1, q):
            return (p1[0] - p0[0]) * (q[:, 1] - p0[1]) - (p1[1] - p0[1]) * (q[:, 0] - p0[0])
        orient = np.sign(side(a, b, c[None])[0])
        inside = (orient * side(a, b, corners) >= -_TOL) & (orient * side(b, c, corners) >= -_TOL) & \
                 (orient * side(c, a, corners) >= -_TOL) & (np.hypot(*(corners - b).T) > 1e-9) & (w > _TOL)
        q = np.column_stack([s[inside], w[inside]])
    else:
        q = np.zeros((0, 2))
    if not len(q):
        return np.zeros((0, 2))
    pts = np.vstack([[0.0, 0.0], [length, 0.0], q])
    order = np.lexsort((pts[:, 1], pts[:, 0]))

    def cross(o, p, r):
        return (pts[p, 0] - pts[o, 0]) * (pts[r, 1] - pts[o, 1]) - (pts[p, 1] - pts[o, 1]) * (pts[r, 0] - pts[o, 0])

    def half(seq):
        out: list[int] = []
        for i in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], i) <= 1e-15:
                out.pop()
            out.append(int(i))
        return out

    lower = half(order)
    upper = half(order[::-1])
    hull = lower[:-1] + upper[:-1]  # counter-clockwise
    if 0 not in hull or 1 not in hull:
        return None
    k = hull.index(0)
    hull = hull[k:] + hull[:k]
    if len(hull) < 2 or hull[1] != 1:
        return None
    ring = hull[2:]  # counter-clockwise from C back to A: the B-side chain, reversed
    chain = pts[ring[::-1]]
    return a + chain[:, :1] * u + chain[:, 1:] * nrm


def tighten(model: SafeModel, path: np.ndarray, max_passes: int = 60, remember: bool = True) -> np.ndarray:
    """Pull the collision-free polyline ``path`` (N, 2) taut; returns the tightened polyline (M, 2).

    The input must be free in ``model`` (it is returned unchanged otherwise).
    End points never move. A vertex found to stay, between the same two neighbours, is not tried
    again on later passes (its chain and test would be the same); ``remember=False`` tries every
    vertex on every pass (the same answer, for comparison).
    """
    p = [np.asarray(x, dtype=float) for x in path]
    if len(p) < 3 or not model.path_free(np.asarray(p)):
        return np.asarray(p)
    corners = model.corners
    settled: set = set()  # vertices (with their neighbours) already found to stay: the same test gives the same
    for _ in range(max_passes):
        changed = False
        i = 1
        while i < len(p) - 1:
            a, b, c = p[i - 1], p[i], p[i + 1]
            key = (a.tobytes(), b.tobytes(), c.tobytes())
            if remember and key in settled:
                i += 1
                continue
            chain = _hull_chain(a, b, c, corners)
            if chain is not None:
                new = np.vstack([a, chain, c]) if len(chain) else np.vstack([a, c])
                old_len = np.hypot(*(b - a)) + np.hypot(*(c - b))
                new_len = float(np.sum(np.hypot(*np.diff(new, axis=0).T)))
                if new_len < old_len - 1e-10 and model.path_free(new):
                    p[i:i + 1] = list(chain)
                    changed = True
                    i += max(len(chain), 1)
                    continue
            settled.add(key)
            i += 1
        if not changed:
            break
    return np.asarray(p)
