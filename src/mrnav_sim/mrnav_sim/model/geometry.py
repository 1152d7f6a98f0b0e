"""Exact 2-D distances between points, segments and obstacles (circles, rectangles, polygons).

Pure numpy, no ROS. Used by scenario validation, the planner's clearance
checks and the run metrics, so every part of mrnav measures clearance the same
way. Distances are signed where stated: negative inside an obstacle.

Shapes: points (M, 2) [m]; segments as two (M, 2) arrays of end points [m].
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

import numpy as np


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance [m] from points ``p`` to segments ``a``-``b``; all (M, 2) or broadcastable."""
    p = np.asarray(p, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)
    t = np.where(denom > 0.0, np.sum((p - a) * ab, axis=-1) / np.where(denom > 0.0, denom, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    diff = p - (a + t[..., np.newaxis] * ab)
    return np.hypot(diff[..., 0], diff[..., 1])


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segments_intersect(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """True where closed segment a-b touches or crosses closed segment c-d (broadcasting, (..., 2))."""
    a, b, c, d = (np.asarray(x, dtype=float) for x in (a, b, c, d))
    d1 = _cross(b - a, c - a)
    d2 = _cross(b - a, d - a)
    d3 = _cross(d - c, a - c)
    d4 = _cross(d - c, b - c)
    proper = (d1 * d2 < 0.0) & (d3 * d4 < 0.0)
    # Touching / collinear cases: an end point lies on the other segment.
    eps = 1e-15
    touch = (
        (point_segment_distance(c, a, b) <= eps)
        | (point_segment_distance(d, a, b) <= eps)
        | (point_segment_distance(a, c, d) <= eps)
        | (point_segment_distance(b, c, d) <= eps)
    )
    return proper | touch


def segment_segment_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distance [m] between closed segments a-b and c-d (broadcasting over leading axes).

    Where :func:`segments_intersect` finds them touching, one of the four end-point distances here is
    within its 1e-15 m already: only the proper crossings are tested on top (the same answer)."""
    a, b, c, d = (np.asarray(x, dtype=float) for x in (a, b, c, d))
    dist = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    proper = (_cross(b - a, c - a) * _cross(b - a, d - a) < 0.0) & (_cross(d - c, a - c) * _cross(d - c, b - c) < 0.0)
    return np.where(proper | (dist <= 1e-15), 0.0, dist)


@dataclass(frozen=True)
class Circle:
    """Disc obstacle: ``center`` (2,) [m], ``radius`` [m]."""

    center: tuple[float, float]
    radius: float

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] from points (M, 2) to the disc boundary; negative inside."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return np.linalg.norm(pts - np.asarray(self.center), axis=1) - self.radius

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distance [m] from segments a-b (M, 2) to the disc (0 when they touch or cross it)."""
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        c = np.broadcast_to(np.asarray(self.center, dtype=float), a.shape)
        return np.maximum(point_segment_distance(c, a, b) - self.radius, 0.0)

    def bounds(self) -> tuple[float, float, float, float]:
        cx, cy = self.center
        return cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius


@dataclass(frozen=True)
class Polygon:
    """Simple polygon obstacle with ``vertices`` ((K, 2) tuple of points [m]), either orientation."""

    vertices: tuple[tuple[float, float], ...]

    @property
    def array(self) -> np.ndarray:
        return np.asarray(self.vertices, dtype=float)

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        v = self.array
        return v, np.roll(v, -1, axis=0)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True for points (M, 2) inside or on the polygon (even-odd rule plus boundary)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return self._contains(pts, self._boundary_distance(pts))

    def _contains(self, pts: np.ndarray, boundary: np.ndarray) -> np.ndarray:
        """:meth:`contains` of points (M, 2) whose :meth:`_boundary_distance` (M,) [m] is known."""
        v0, v1 = self.edges()
        x = pts[:, 0:1]
        y = pts[:, 1:2]
        x0, y0, x1, y1 = v0[:, 0], v0[:, 1], v1[:, 0], v1[:, 1]
        straddle = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside = np.count_nonzero(straddle & (x < x_cross), axis=1) % 2 == 1
        return inside | (boundary <= 1e-12)

    def _boundary_distance(self, pts: np.ndarray) -> np.ndarray:
        v0, v1 = self.edges()
        d = point_segment_distance(pts[:, np.newaxis, :], v0[np.newaxis], v1[np.newaxis])
        return d.min(axis=1)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] from points (M, 2) to the polygon boundary; negative inside."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        d = self._boundary_distance(pts)
        return np.where(self._contains(pts, d), -d, d)

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distance [m] from segments a-b (M, 2) to the polygon (0 when they touch, cross or lie inside)."""
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        v0, v1 = self.edges()
        d = segment_segment_distance(a[:, np.newaxis], b[:, np.newaxis], v0[np.newaxis], v1[np.newaxis]).min(axis=1)
        return np.where(self.contains(a), 0.0, d)

    def bounds(self) -> tuple[float, float, float, float]:
        v = self.array
        return float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max())

    def area(self) -> float:
        """Signed area [m^2] (positive for counter-clockwise vertices)."""
        v0, v1 = self.edges()
        return 0.5 * float(np.sum(_cross(v0, v1)))


@dataclass(frozen=True)
class Rectangle(Polygon):
    """Axis-aligned rectangle obstacle from ``min`` (2,) to ``max`` (2,) corners [m]."""

    @classmethod
    def from_corners(cls, lo: tuple[float, float], hi: tuple[float, float]) -> "Rectangle":
        (x0, y0), (x1, y1) = lo, hi
        return cls(vertices=((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    @property
    def lo(self) -> tuple[float, float]:
        return self.vertices[0]

    @property
    def hi(self) -> tuple[float, float]:
        return self.vertices[2]

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        lo = np.asarray(self.lo)
        hi = np.asarray(self.hi)
        center = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        q = np.abs(pts - center) - half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(np.max(q, axis=1), 0.0)
        return outside + inside


Obstacle = Union[Circle, Rectangle, Polygon]


def min_signed_distance(obstacles: list[Obstacle], points: np.ndarray) -> np.ndarray:
    """Smallest signed distance [m] from each point (M, 2) to any obstacle (+inf if there are none)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    out = np.full(pts.shape[0], np.inf)
    for obstacle in obstacles:
        out = np.minimum(out, obstacle.signed_distance(pts))
    return out


def nearest_obstacle(obstacles: list[Obstacle], point: np.ndarray) -> tuple[int, float]:
    """(index into ``obstacles``, signed distance [m]) of the obstacle nearest to ``point`` (1, 2) [m]."""
    each = [float(ob.signed_distance(point)[0]) for ob in obstacles]
    k = int(np.argmin(each))
    return k, each[k]


def obstacle_phrase(obstacles: list[Obstacle], k: int, d: float, file_index: Optional[int] = None,
                    map_from: Optional[int] = None) -> str:
    """``inside obstacles[i] (a circle)`` or ``0.100 m from obstacles[i] (a circle)``, for the ``k``-th obstacle at
    signed distance ``d`` [m]; ``i`` is its position in the scenario file (``file_index``, else ``k``). Obstacles
    from ``map_from`` on are the scenario map's blocked cells (:mod:`mrnav_sim.model.occupancy_map`), named by
    where they are."""
    if map_from is not None and k >= map_from:
        x0, y0, x1, y1 = obstacles[k].bounds()
        which = f"the map's blocked cells (occupied or unknown) at x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m"
    else:
        which = f"obstacles[{k if file_index is None else file_index}] (a {type(obstacles[k]).__name__.lower()})"
    return f"inside {which}" if d < 0 else f"{d:.3f} m from {which}"


def min_segment_distance(obstacles: list[Obstacle], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest distance [m] from each segment a-b ((M, 2) each) to any obstacle (+inf if none)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    out = np.full(a.shape[0], np.inf)
    for obstacle in obstacles:
        out = np.minimum(out, obstacle.segment_distance(a, b))
    return out


def wall_distance(bounds: tuple[float, float, float, float], points: np.ndarray) -> np.ndarray:
    """Distance [m] from points (M, 2) to the nearest workspace wall; negative outside the workspace.

    ``bounds`` is ``(xmin, ymin, xmax, ymax)`` [m]. For a polyline, the
    minimum over its vertices is exact (the workspace is convex).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    xmin, ymin, xmax, ymax = bounds
    return np.min(np.stack([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]]), axis=0)
