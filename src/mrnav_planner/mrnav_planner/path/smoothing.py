"""Smooth reference curves through a planned polyline, parametrised by arc length.

Three curve kinds, all exposing :class:`Curve` (position and tangent heading as
functions of the arc length ``s`` [m]):

* ``spline``: a natural cubic spline x(u), y(u) through the polyline vertices
  (long straight segments get extra knots every ``knot_spacing`` metres so the
  spline stays close to them), with ``u`` the chord length, then
  re-parametrised by its own arc length (numerically, on a fine grid).
* ``polynomial``: the paper's form y(x) (Eqs. 14 to 18), a least-squares
  polynomial of degree <= ``degree`` fitted to the densely sampled polyline;
  only offered where x increases or decreases strictly along the path.
* ``polyline``: the polyline itself, the last safe fall-back.

Whether a curve keeps the clearance is not decided here: the planner checks the
dense timed reference exactly and falls back to a closer-fitting curve.
"""
from __future__ import annotations

import math

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class Curve:
    """A planar curve sampled finely: ``s`` (F,) [m] arc length, ``xy`` (F, 2) [m], ``kind``."""

    s: np.ndarray
    xy: np.ndarray
    kind: str

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def position(self, s: np.ndarray) -> np.ndarray:
        """Points (M, 2) [m] at arc lengths ``s`` (M,) [m] (linear between fine samples)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.column_stack([np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1])])

    def heading(self, s: np.ndarray) -> np.ndarray:
        """Tangent heading [rad] at arc lengths ``s`` (M,), from the fine samples (central differences)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.interp(s, self.s, self._fine_headings())

    def _fine_headings(self) -> np.ndarray:
        """Unwrapped tangent heading (F,) [rad] at the fine samples, computed once per curve (a timing that
        lowers its speed asks again). At the ends one-sided differences of second order: of first order, a curve
        that leaves its start along a given heading and bends at once (``start_heading``) began 7 mrad off it."""
        ang = self.__dict__.get("_headings")
        if ang is None:
            d = np.gradient(self.xy, self.s, axis=0, edge_order=2) if len(self.s) > 2 else \
                np.diff(self.xy, axis=0).repeat(2, 0)
            ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
            object.__setattr__(self, "_headings", ang)  # a cache, not a field (the curve is frozen)
        return ang


def _from_points(pts: np.ndarray, kind: str) -> Curve:
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])
    if not keep.all():  # (else the lengths are those just computed)
        pts = pts[keep]
        seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    return Curve(s=s, xy=pts, kind=kind)


def densify(path: np.ndarray, spacing: float) -> np.ndarray:
    """Insert points on segments longer than ``spacing`` [m] so that no piece is longer."""
    p = np.asarray(path, dtype=float)
    out = [p[0]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / spacing)))
        t = np.arange(1, n + 1)[:, None] / n
        out.extend(a + t * (b - a))
    return np.asarray(out)


def polyline_curve(path: np.ndarray) -> Curve:
    """The polyline itself as a curve."""
    return _from_points(np.asarray(path, dtype=float), "polyline")


def spline_curve(path: np.ndarray, knot_spacing: float = 0.25, fine: float = 0.002,
                 start_heading: Optional[float] = None) -> Curve:
    """Natural cubic spline through the vertices of ``path`` (N, 2), sampled every ``fine`` metres; with
    ``start_heading`` [rad] it leaves the start along that heading (its first derivative there the unit vector of
    it, the knots parametrised by chord length) instead of with no curvature."""
    p = densify(path, knot_spacing)
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    keep = np.concatenate([[True], np.diff(u) > 1e-9])
    p, u = p[keep], u[keep]
    if len(p) < 3 and start_heading is None:
        return polyline_curve(p)
    if len(p) < 2:
        return polyline_curve(p)
    bc = "natural" if start_heading is None else \
        ((1, np.array([math.cos(start_heading), math.sin(start_heading)])), (2, np.zeros(2)))
    spline = CubicSpline(u, p, bc_type=bc, axis=0)
    uu = np.linspace(0.0, u[-1], max(int(np.ceil(u[-1] / fine)) + 1, 3))
    return _from_points(spline(uu), "spline")


def polynomial_curve(path: np.ndarray, degree: int = 6, fine: float = 0.002) -> Optional[Curve]:
    """Least-squares polynomial y(x) of degree <= ``degree`` (Eqs. 14-18), or None if x is not monotone."""
    p = densify(np.asarray(path, dtype=float), 0.02)
    dx = np.diff(p[:, 0])
    if not (np.all(dx > 1e-9) or np.all(dx < -1e-9)):
        return None
    deg = int(min(degree, len(p) - 1))
    coef = np.polynomial.polynomial.Polynomial.fit(p[:, 0], p[:, 1], deg)
    x0, x1 = p[0, 0], p[-1, 0]
    n = max(int(np.ceil(abs(x1 - x0) / fine)) + 1, 3)
    xs = np.linspace(x0, x1, n)
    ys = coef(xs)
    ys[0], ys[-1] = p[0, 1], p[-1, 1]
    return _from_points(np.column_stack([xs, ys]), "polynomial")


def vertex_spline(curve: Curve, fine: float = 0.002) -> tuple[Curve, float]:
    """The natural cubic spline through every vertex of the polyline ``curve`` (knots at the vertices' arc lengths),
    sampled every ``fine`` metres, and a bound [m] on its distance from the polyline.

    A robot timed slower than a polyline's vertices were sampled at (a velocity-tuned slow-down along a
    reference polyline) turns nowhere inside a chord and by a whole vertex's angle at once, so its wheel
    speeds step from one sample to the next; along the spline they change smoothly. The bound is that of
    linear interpolation, ``h^2 / 8 max |p''|`` per piece ``h`` long (``p''`` is linear on a piece, so its
    largest norm is at one end): no point of the spline is farther than that from the chord beside it, so it
    bounds how much closer than the polyline the spline may come to anything (about ``kappa l^2 / 8``
    between vertices ``l`` apart). With fewer than three vertices the polyline itself is returned (0 m).
    """
    if len(curve.s) < 3:
        return curve, 0.0
    spline = CubicSpline(curve.s, curve.xy, bc_type="natural", axis=0)
    u = np.linspace(0.0, curve.length, max(int(np.ceil(curve.length / fine)) + 1, 3))
    pts = spline(u)
    pts[0], pts[-1] = curve.xy[0], curve.xy[-1]  # the start and the goal exactly
    c3, c2 = spline.c[0], spline.c[1]  # piece i: p = c3 t^3 + c2 t^2 + c1 t + c0, t = u - s_i in [0, h_i]
    h = np.diff(curve.s)
    at_start = np.hypot(*(2.0 * c2).T)
    at_end = np.hypot(*(6.0 * c3 * h[:, None] + 2.0 * c2).T)
    return _from_points(pts, "spline"), float(np.max(h * h / 8.0 * np.maximum(at_start, at_end)))
