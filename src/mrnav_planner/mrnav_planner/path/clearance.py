"""Collision model of the planner and the exact clearance check of its output.

Two different things live here, on purpose side by side:

* :class:`SafeModel`, the planner's *own* obstacle model: every obstacle is
  inflated by ``R = radius + clearance + margin`` and replaced by convex
  polygons that **contain** the inflated obstacle (a circle becomes a
  circumscribed regular polygon; a polygon is split into convex pieces, each
  replaced by its Minkowski sum with a circumscribed regular polygon). A path
  that does not enter these polygons and stays inside the workspace shrunk by
  ``R`` therefore keeps ``radius + clearance`` from every obstacle and wall.
  Segment tests are exact separating-axis tests on these convex polygons,
  vectorised over many segments.
* :func:`exact_clearance`, the final word: the distance of a dense polyline
  to the *original* obstacles and walls, computed exactly with
  :mod:`mrnav_sim.model.geometry` (circles, rectangles, polygons). The planner never
  returns a reference that fails it.
"""
from __future__ import annotations

from dataclasses import dataclass
import itertools
import math
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from mrnav_sim.model.geometry import Circle, Obstacle, Polygon, wall_distance

_TOL = 1e-9
_PAIRS_AT_ONCE = 4_000_000  # (point or segment, polygon [, edge]) pairs a segment or point test takes at once
_DISCS_KEPT = 4096  # discs whose polygon a model keeps for :meth:`SafeModel.with_discs` (about 2 kB each)


def _segment_distances(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, N) distances [m] from centres c (K, 2) to segments a-b ((N, 2) each), with sqrt like
    :func:`_distances` (for the bounding-circle pruning, which keeps 1e-9 m to spare)."""
    abx, aby = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    denom = abx * abx + aby * aby
    cx = c[:, 0, None] - a[None, :, 0]
    cy = c[:, 1, None] - a[None, :, 1]
    t = np.clip((cx * abx + cy * aby) / np.where(denom > 0.0, denom, 1.0), 0.0, 1.0)
    dx = cx - t * abx
    dy = cy - t * aby
    return np.sqrt(dx * dx + dy * dy)


def _distances(p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(M, K) distances [m] between points p (M, 2) and centres c (K, 2), as sqrt(dx^2 + dy^2) (several times
    faster than hypot; for the bounding-circle tests, which keep 1e-9 m or more to spare)."""
    dx = p[:, None, 0] - c[None, :, 0]
    dy = p[:, None, 1] - c[None, :, 1]
    return np.sqrt(dx * dx + dy * dy)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of points (M, 2) [m]; returns (H, 2)."""
    pts = np.unique(np.round(np.asarray(points, dtype=float), 12), axis=0)
    if len(pts) <= 2:
        return pts

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0.0:
                out.pop()
            out.append(tuple(p))
        return out

    lower = half(pts)
    upper = half(pts[::-1])
    return np.asarray(lower[:-1] + upper[:-1])


def _is_convex(v: np.ndarray) -> bool:
    d1 = np.roll(v, -1, axis=0) - v
    d2 = np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0)
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return bool(np.all(cross >= -1e-12) or np.all(cross <= 1e-12))


def triangulate(vertices: np.ndarray) -> list[np.ndarray]:
    """Split a simple polygon (K, 2) into convex pieces (itself if convex, else ear-clipped triangles)."""
    v = np.asarray(vertices, dtype=float)
    if _is_convex(v):
        return [v]
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    if area < 0:
        v = v[::-1]
    idx = list(range(len(v)))
    tris = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(v) ** 2:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = v[i0], v[i1], v[i2]
            if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 1e-15:
                continue  # reflex or degenerate corner, not an ear
            others = [v[j] for j in idx if j not in (i0, i1, i2)]
            inside = False
            for p in others:
                d1 = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
                d2 = (c[0] - b[0]) * (p[1] - b[1]) - (c[1] - b[1]) * (p[0] - b[0])
                d3 = (a[0] - c[0]) * (p[1] - c[1]) - (a[1] - c[1]) * (p[0] - c[0])
                if d1 >= 0 and d2 >= 0 and d3 >= 0:
                    inside = True
                    break
            if not inside:
                tris.append(np.array([a, b, c]))
                idx.pop(k)
                break
    tris.append(v[idx])
    return tris


@dataclass
class SafeModel:
    """Convex polygons containing the obstacles inflated by ``inflation`` [m], plus the shrunk workspace.

    Attributes
    ----------
    box : (4,) array
        ``(xmin, ymin, xmax, ymax)`` of the workspace shrunk by ``inflation`` [m].
    polygons : list of (K_i, 2) arrays
        Counter-clockwise convex polygons [m].
    normals, offsets, verts : arrays (P, E, 2), (P, E), (P, E, 2)
        Padded half-plane form: inside polygon i iff ``normals[i] @ x <= offsets[i]`` for all edges.
    corners : (S, 2) array
        Polygon vertices inside the box and outside every other polygon: the only points where a
        shortest path can bend (used by the tightening).
    inflation : float
        ``radius + clearance + margin`` [m].
    """

    box: np.ndarray
    polygons: list
    normals: np.ndarray
    offsets: np.ndarray
    verts: np.ndarray
    corners: np.ndarray
    inflation: float

    @classmethod
    def build(cls, bounds: Sequence[float], obstacles: Sequence[Obstacle], inflation: float,
              sides: int = 32) -> "SafeModel":
        """Build the model for workspace ``bounds`` and ``obstacles`` inflated by ``inflation`` [m]."""
        xmin, ymin, xmax, ymax = bounds
        box = np.array([xmin + inflation, ymin + inflation, xmax - inflation, ymax - inflation])
        ang = (np.arange(sides) + 0.5) * 2.0 * math.pi / sides
        unit = np.column_stack([np.cos(ang), np.sin(ang)]) / math.cos(math.pi / sides)
        polys = []
        for ob in obstacles:
            if isinstance(ob, Circle):
                polys.append(np.asarray(ob.center) + (ob.radius + inflation) * unit)
            else:
                for piece in triangulate(np.asarray(ob.vertices, dtype=float)):
                    pts = (piece[:, None, :] + inflation * unit[None]).reshape(-1, 2)
                    polys.append(convex_hull(pts))
        return cls._from_polygons(box, polys, inflation)

    @classmethod
    def _from_polygons(cls, box: np.ndarray, polys: list, inflation: float, corners: bool = True,
                       rows: "list | None" = None) -> "SafeModel":
        """The model of convex polygons ``polys``; ``rows`` holds each one's :func:`_polygon_rows` where
        they are known already (None: computed here), e.g. a disc's, kept by :meth:`with_discs`."""
        emax = max((len(p) for p in polys), default=3)
        n_p = len(polys)
        rows = [r if r is not None else _polygon_rows(p) for p, r in zip(polys, rows or [None] * n_p)]
        normals = np.zeros((n_p, emax, 2))
        offsets = np.zeros((n_p, emax))
        verts = np.zeros((n_p, emax, 2))
        by_size: dict = {}  # polygons of k edges, padded to emax edges together (by repeating edges)
        for i, p in enumerate(polys):
            by_size.setdefault(len(p), []).append(i)
        for k, idx in by_size.items():
            pad = np.arange(emax) % k
            normals[idx] = np.stack([rows[i][0] for i in idx])[:, pad]
            offsets[idx] = np.stack([rows[i][1] for i in idx])[:, pad]
            verts[idx] = np.stack([polys[i] for i in idx])[:, pad]
        model = cls(box=box, polygons=polys, normals=normals, offsets=offsets, verts=verts,
                    corners=np.zeros((0, 2)), inflation=inflation)
        model._rows = rows
        model._nx = np.ascontiguousarray(normals[..., 0])  # (P, E) each: contiguous rows gather faster
        model._ny = np.ascontiguousarray(normals[..., 1])
        model._vx = np.ascontiguousarray(verts[..., 0])
        model._vy = np.ascontiguousarray(verts[..., 1])
        model._centres = np.array([r[2] for r in rows]).reshape(-1, 2)
        model._radii = np.array([r[3] for r in rows])
        if polys and corners:  # (without: no corners, for a model only combined with another's tests)
            allv = np.concatenate(polys)
            owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(polys)])
            keep = model.in_box(allv)
            # a vertex can be inside only the polygons whose bounding circle holds it: only those pairs
            # (the pairs from a k-d tree: a dense (V, P) array of 3000 circles took 2 GB)
            near = cKDTree(allv).query_ball_point(model._centres, model._radii + 1e-6)
            pi = np.repeat(np.arange(n_p), [len(v) for v in near])
            vi = np.fromiter(itertools.chain.from_iterable(near), dtype=np.int64, count=len(pi))
            other = owner[vi] != pi
            vi, pi = vi[other], pi[other]
            n = model.normals[pi]
            depth = np.min(model.offsets[pi] - (allv[vi, 0, None] * n[..., 0] + allv[vi, 1, None] * n[..., 1]), axis=1)
            keep[vi[depth > _TOL]] = False
            model.corners = allv[keep]
        return model

    def with_discs(self, centers: np.ndarray, radius: float, sides: int = 32) -> "SafeModel":
        """A copy with extra disc obstacles of ``radius`` [m] (already inflated by the caller).

        Each disc's polygon and edge normals are kept on this model by centre, radius and sides: the
        detours round robots parked at their goals ask for sets of the same few discs again and again."""
        ang = (np.arange(sides) + 0.5) * 2.0 * math.pi / sides
        unit = np.column_stack([np.cos(ang), np.sin(ang)]) / math.cos(math.pi / sides)
        kept = self.__dict__.setdefault("_disc_rows", {})
        discs = []
        for c in np.atleast_2d(centers):
            key = (np.asarray(c, dtype=float).tobytes(), float(radius), int(sides))
            if key not in kept:
                if len(kept) >= _DISCS_KEPT:
                    kept.pop(next(iter(kept)))  # the oldest
                poly = np.asarray(c) + radius * unit
                kept[key] = (poly, _polygon_rows(poly))
            discs.append(kept[key])
        polys = list(self.polygons) + [d[0] for d in discs]
        model = SafeModel._from_polygons(self.box, polys, self.inflation,
                                         rows=list(self.__dict__.get("_rows") or [None] * len(self.polygons))
                                         + [d[1] for d in discs])
        model._base = self  # what it extends (see :meth:`extension`)
        return model

    def extension(self) -> "tuple[SafeModel, SafeModel] | None":
        """(the model this one was made from by :meth:`with_discs`, a model of the added polygons alone),
        or None. Every test here is a minimum or a conjunction over polygons, so this model's answers
        are those of the two combined (the quarter-orbit cell graphs reuse the first one's work). The second
        has no ``corners`` (it is only combined with the first, never searched alone)."""
        base = self.__dict__.get("_base")
        if base is None:
            return None
        added = self.__dict__.get("_added")
        if added is None:
            n_base = len(base.polygons)
            added = self._added = SafeModel._from_polygons(self.box, self.polygons[n_base:], self.inflation,
                                                           corners=False, rows=self._rows[n_base:])
        return base, added

    # ----------------------------------------------------------------- points
    def clearance_bound(self, points: np.ndarray, reach: float, chunk: int = 20000) -> np.ndarray:
        """Lower bound [m] on the distance of points (M, 2) to every polygon (negative: inside one).

        Exact support-function bound ``max_e (n_e.x - offset_e)`` for points within ``reach`` of a
        polygon's bounding circle; for the others the bounding-circle distance (>= reach) is returned.
        The bounding-circle distances of all points to all polygons are one (P, M) array (``chunk``
        points at a time, to bound memory); the support bound is computed only for the near pairs.
        """
        p = np.atleast_2d(points)
        if len(p) > chunk:
            return np.concatenate([self.clearance_bound(p[s:s + chunk], reach, chunk)
                                   for s in range(0, len(p), chunk)])
        if not self.polygons:
            return np.full(len(p), np.inf)
        d = _distances(self._centres, p) - self._radii[:, None]  # (P, M)
        near = d < reach
        d[near] = np.inf
        cols, rows = np.nonzero(near)
        if len(rows):  # n.x written out (a matrix product rounds differently with the batch's shape)
            proj = p[rows, 0, None] * self._nx[cols] + p[rows, 1, None] * self._ny[cols]  # (Q, E)
            d[cols, rows] = -np.min(self.offsets[cols] - proj, axis=1)
        return np.min(d, axis=0)

    def in_box(self, points: np.ndarray) -> np.ndarray:
        """True for points (M, 2) inside the shrunk workspace (touching allowed)."""
        p = np.atleast_2d(points)
        b = self.box
        return (p[:, 0] >= b[0] - _TOL) & (p[:, 0] <= b[2] + _TOL) & (p[:, 1] >= b[1] - _TOL) & \
               (p[:, 1] <= b[3] + _TOL)

    def penetration(self, points: np.ndarray) -> np.ndarray:
        """(M, P) depth of each point inside each polygon: min over edges of ``offset - n.x`` (> 0 inside)."""
        p = np.atleast_2d(points)
        if not self.polygons:
            return np.full((len(p), 0), -np.inf)
        proj = np.einsum("mk,pek->mpe", p, self.normals)
        return np.min(self.offsets[None] - proj, axis=2)

    def points_free(self, points: np.ndarray) -> np.ndarray:
        """True for points (M, 2) inside the box and not strictly inside any polygon."""
        p = np.atleast_2d(points)
        rows = max(_PAIRS_AT_ONCE // max(self.normals.size // 2, 1), 1) if self.polygons else len(p)
        if len(p) > rows:  # (M, P, E) a block of points at a time
            return np.concatenate([self.points_free(p[s:s + rows]) for s in range(0, len(p), rows)])
        ok = self.in_box(p)
        if self.polygons:
            ok &= np.all(self.penetration(p) <= _TOL, axis=1)
        return ok

    # --------------------------------------------------------------- segments
    def segments_free(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True for segments a-b ((M, 2) each) that stay in the box and do not cross into any polygon.

        Exact separating-axis test (polygon edge normals and the segment normal) with a 1e-9 m
        tolerance, so a segment may touch or slide along a polygon's boundary. Only the pairs whose
        bounding circles overlap are tested (the others are separated anyway): cost grows with the
        pairs that are near, not with segments x polygons.
        """
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        rows = max(_PAIRS_AT_ONCE // max(len(self._centres), 1), 1)
        if len(a) > rows:  # (M, P) pairs a block of segments at a time: bounded memory with many obstacles
            return np.concatenate([self.segments_free(a[s:s + rows], b[s:s + rows]) for s in range(0, len(a), rows)])
        ok = self.in_box(a) & self.in_box(b)
        if not self.polygons or not len(a):
            return ok
        mid = 0.5 * (a + b)
        half = 0.5 * np.hypot(*(b - a).T)
        gap = _distances(mid, self._centres)
        near = gap <= half[:, None] + self._radii[None] + 1e-6  # (M, P) bounding circles overlap
        seg_i, poly_i = np.nonzero(near & ok[:, None])
        if not len(seg_i):
            return ok
        # n.x written out on contiguous (Q, E) gathers (the same sums as an einsum over (Q, E, 2), faster)
        nx, ny, offsets = self._nx[poly_i], self._ny[poly_i], self.offsets[poly_i]  # (Q, E)
        sa, sb = a[seg_i], b[seg_i]
        pa = sa[:, 0, None] * nx + sa[:, 1, None] * ny
        pb = sb[:, 0, None] * nx + sb[:, 1, None] * ny
        sep_edge = np.any(np.minimum(pa, pb) >= offsets - _TOL, axis=1)  # (Q,)
        d = sb - sa
        length = np.hypot(d[:, 0], d[:, 1])
        m = np.column_stack([-d[:, 1], d[:, 0]]) / np.where(length > 0, length, 1.0)[:, None]
        pv = m[:, 0, None] * self._vx[poly_i] + m[:, 1, None] * self._vy[poly_i]
        base = np.sum(m * sa, axis=1)[:, None]
        sep_seg = (np.all(pv >= base - _TOL, axis=1) | np.all(pv <= base + _TOL, axis=1)) & (length > 0)
        hit = ~(sep_edge | sep_seg)
        ok[seg_i[hit]] = False
        return ok

    def path_free(self, path: np.ndarray) -> bool:
        """True if every segment of the polyline (N, 2) is free."""
        p = np.asarray(path, dtype=float)
        if len(p) < 2:
            return bool(self.points_free(p).all())
        return bool(np.all(self.segments_free(p[:-1], p[1:])))


def _polygon_rows(p: np.ndarray) -> tuple:
    """Of a convex counter-clockwise polygon (K, 2) [m]: its edges' outward unit normals (K, 2), their
    offsets (K,) [m] (inside iff ``normals @ x <= offsets``), its vertices' mean (2,) [m] and the
    radius [m] of the circle about it that holds every vertex (the bounding circle)."""
    e = np.roll(p, -1, axis=0) - p
    n = np.column_stack([e[:, 1], -e[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    centre = p.mean(axis=0)
    return n, np.sum(n * p, axis=1), centre, float(np.max(np.hypot(*(p - centre).T)))


def exact_clearance(path: np.ndarray, bounds: Sequence[float], obstacles: Sequence[Obstacle]) -> float:
    """Smallest exact distance [m] from the polyline (N, 2) to any obstacle or wall.

    Segment-to-obstacle distances are exact for circles, rectangles and polygons
    (:func:`mrnav_sim.model.geometry.min_segment_distance`); a segment inside an
    obstacle counts as 0 and a vertex inside an obstacle as its (negative)
    signed distance. The wall distance is exact from the vertices because the
    workspace is convex.

    The exact distances are computed only where they can lower the answer: an obstacle's bounding
    circle (centre ``c``, radius ``R``) gives the lower bound ``|x - c| - R`` of a vertex's signed
    distance and of a segment's distance, its bounding box another (a vertex's distance from the box
    when outside it; for a segment, the smaller of its ends' less half its length), and vertices and
    segments whose bound is not below the smallest distance found so far are skipped (the result is
    the same as testing every pair). Every vertex is bounded first, the segments after: a segment's
    distance is also at least the smaller of its ends' distances less half its length (distance is
    1-Lipschitz; an end's exact signed distance where it was computed, its bound where it was
    skipped), so on a dense reference only the segments next to the closest vertices are measured.
    """
    p = np.asarray(path, dtype=float)
    best = float(np.min(wall_distance(tuple(bounds), p)))
    if not obstacles:
        return best
    a, b = (p[:-1], p[1:]) if len(p) > 1 else (p, p)
    box = np.array([ob.bounds() for ob in obstacles])  # (P, 4) x0, y0, x1, y1
    centre = 0.5 * (box[:, :2] + box[:, 2:])  # (P, 2)
    radius = 0.5 * np.hypot(box[:, 2] - box[:, 0], box[:, 3] - box[:, 1]) + 1e-9
    # every obstacle's bounds in one batch: (P, N) for the vertices, (P, N - 1) for the segments
    lb_vert = _distances(p, centre).T - radius[:, None]
    lb_seg = _segment_distances(centre, a, b) - radius[:, None]
    # the obstacle's bounding box is tighter for long shapes: a vertex outside it is at least its
    # distance from the box away, and every point of a segment lies within half its length of an end
    gx = np.maximum(np.maximum(box[:, 0, None] - p[None, :, 0], p[None, :, 0] - box[:, 2, None]), 0.0)
    gy = np.maximum(np.maximum(box[:, 1, None] - p[None, :, 1], p[None, :, 1] - box[:, 3, None]), 0.0)
    outside = np.sqrt(gx * gx + gy * gy) - 1e-9  # (P, N)
    lb_vert = np.maximum(lb_vert, np.where(outside > 0.0, outside, -np.inf))
    nearest = np.argsort(lb_vert.min(axis=1), kind="stable")  # nearest obstacles first: best drops early
    for j in nearest:
        idx = np.flatnonzero(lb_vert[j] < best)
        if len(idx):
            d = obstacles[j].signed_distance(p[idx])
            lb_vert[j, idx] = d  # the exact value: a tighter bound of the segments at this vertex
            best = min(best, float(np.min(d)))
    if len(p) < 2:
        return best
    half = 0.5 * np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
    lb_seg = np.maximum(lb_seg, np.minimum(outside[:, :-1], outside[:, 1:]) - half[None] - 1e-9)
    lb_seg = np.maximum(lb_seg, np.minimum(lb_vert[:, :-1], lb_vert[:, 1:]) - half[None] - 1e-9)
    for j in nearest:
        idx = np.flatnonzero(lb_seg[j] < best)
        if len(idx):
            best = min(best, float(np.min(obstacles[j].segment_distance(a[idx], b[idx]))))
    return best


def polyline_length(path: np.ndarray) -> float:
    """Length [m] of a polyline (N, 2)."""
    d = np.diff(np.asarray(path, dtype=float), axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


__all__ = ["SafeModel", "exact_clearance", "polyline_length", "convex_hull", "triangulate", "Polygon"]
