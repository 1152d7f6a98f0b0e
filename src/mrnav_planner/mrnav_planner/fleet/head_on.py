"""Why two robots cannot get past each other: a way too narrow for two, met head-on (the words of exit 3).

When no attempt places a fleet, the planner names the two robots and where one got stuck. Where the
reason is the commonest one, two robots whose paths run along the same narrow way in opposite
directions, :func:`narrow_meeting` says so, with the narrowest width and where the narrow stretch lies,
so that a user sees at once what the scene lacks (a bay, a wider way).

Plain numpy and the planner's safe model: no ROS. Lengths in metres.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from scipy.spatial import cKDTree

from mrnav_planner.path.clearance import SafeModel

STEP = 0.01  # [m] resolution of the width across a path
REACH = 1.0  # [m] widths are measured up to this far on either side
SAMPLES = 400  # widths measured at this many points of the shared stretch at most (evenly spread)


def extents(model: SafeModel, xy: np.ndarray, heading: np.ndarray, reach: float = REACH,
            step: float = STEP) -> np.ndarray:
    """Free room [m] (M, 2) for robot centres to the left and to the right of the path at the points ``xy`` (M, 2)
    [m], heading ``heading`` (M,) [rad]: how far a centre can move that way, in ``step``s [m] up to ``reach`` [m],
    inside the free space of ``model`` (the workspace shrunk and the obstacles grown by the safety radius and
    margin)."""
    n = np.column_stack([-np.sin(heading), np.cos(heading)])  # left normals (M, 2)
    k = np.arange(1, int(round(reach / step)) + 1) * step  # (S,)
    out = np.zeros((len(xy), 2))
    for col, side in enumerate((1.0, -1.0)):
        pts = xy[:, None, :] + side * k[None, :, None] * n[:, None, :]  # (M, S, 2)
        free = model.points_free(pts.reshape(-1, 2)).reshape(len(xy), len(k))
        blocked = ~free
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(k))  # steps free before the first blocked
        out[:, col] = first * step
    return out


def widths(model: SafeModel, xy: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Free width [m] (M,) for robot centres across the path at the points ``xy`` (M, 2) [m], heading ``heading``
    (M,) [rad]: the room to the left plus the room to the right (:func:`extents`)."""
    return extents(model, xy, heading).sum(axis=1)


def _narrow_stretch(a: np.ndarray, b: np.ndarray, model: SafeModel, distance: float, ahead: bool) -> Optional[tuple]:
    """The part of path ``a`` (K, 2) [m] within ``distance`` [m] of path ``b`` (L, 2) where the two head the same way
    (``ahead``) or opposite ways, and where it is too narrow for two centres side by side; None where there is no
    such stretch at least ``distance`` long. Else (words of the stretch, its width, the words of a wider place
    between its narrow parts or of none), as :func:`narrow_meeting` says them."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) < 2 or len(b) < 2:
        return None
    da, db = np.gradient(a, axis=0), np.gradient(b, axis=0)
    near, j = cKDTree(b).query(a)
    dot = np.einsum("ij,ij->i", da, db[j])
    shared = (near < distance) & ((dot > 0.0) if ahead else (dot < 0.0))
    idx = np.flatnonzero(shared)
    if len(idx) < 2:
        return None
    idx = idx[np.unique(np.linspace(0, len(idx) - 1, min(len(idx), SAMPLES)).round().astype(int))]
    ext = extents(model, a[idx], np.arctan2(da[idx, 1], da[idx, 0]))
    w = ext.sum(axis=1)
    is_narrow = w < distance
    narrow = idx[is_narrow]
    if len(narrow) < 2 or math.dist(a[narrow[0]], a[narrow[-1]]) < distance:
        return None
    (x0, y0), (x1, y1) = a[narrow[0]], a[narrow[-1]]
    first, last = np.flatnonzero(is_narrow)[[0, -1]]
    between = np.arange(first, last + 1)
    # places between the narrow parts with room for a robot to stand a distance aside of the path (not a bend's
    # corner, which is wider across the path's heading but leaves no room aside)
    wide = between[~is_narrow[between] & (ext[between].max(axis=1) >= distance)]
    # (each side's room is counted in whole steps up to the first blocked one: the true width is up to two steps more)
    way = (f"the way between ({x0:.2f}, {y0:.2f}) and ({x1:.2f}, {y1:.2f}) m", float(w[is_narrow].min()) + STEP)
    if not len(wide):
        return way + ("nowhere along it lets one wait aside",)
    k = int(wide[np.argmax(w[wide])])
    xw, yw = a[idx[k]]
    return way + (f"but for a wider place near ({xw:.2f}, {yw:.2f}) m (about {float(w[k]):.2f} m) where one could "
                  f"wait aside: the priority orders and detours tried found no timing that uses it",)


def narrow_meeting(a: np.ndarray, b: np.ndarray, model: SafeModel, distance: float) -> Optional[str]:
    """Words for two robots whose solo paths ``a`` (K, 2) and ``b`` (L, 2) [m] run along the same way in opposite
    directions where it is too narrow for their centres to pass ``distance`` [m] apart side by side, or None.

    The shared stretch is the part of ``a`` within ``distance`` of ``b`` where the two head opposite ways; it is
    narrow where the free width for centres across it (:func:`widths`) is below ``distance``. Where a wider place
    lies between its narrow parts (a bay, a junction), the words name that place too: one robot could wait aside
    there, so the scene may be solvable, only not by the orders and detours the planner tried."""
    got = _narrow_stretch(a, b, model, distance, ahead=False)
    if got is None:
        return None
    way, width, aside = got
    return (f"the two meet head-on where {way} is too narrow to pass: about {width:.2f} m wide for their centres, "
            f"{distance:.2f} m (2 radii + clearance) needed side by side" + (", and " if aside.startswith("nowhere")
                                                                              else ", ") + aside)


def polyline_end(xy: np.ndarray) -> float:
    """Length [m] of the polyline ``xy`` (K, 2) [m]."""
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def narrow_overtaking(a: np.ndarray, b: np.ndarray, model: SafeModel, distance: float) -> Optional[str]:
    """Words for two robots whose solo paths ``a`` (K, 2) and ``b`` (L, 2) [m] run along the same narrow way in the
    same direction (one follows the other) and must change order along it, or None: the robot behind at the start
    (the one whose start lies earlier along ``a``) has its goal beyond the other's, so one would have to overtake
    where the way is too narrow for two side by side (a queue into a dead end in the wrong order)."""
    got = _narrow_stretch(a, b, model, distance, ahead=True)
    if got is None:
        return None
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)

    def on(path: np.ndarray, p: np.ndarray) -> Optional[float]:  # how far along ``path`` the point p lies, if on it
        d, k = cKDTree(path).query(p)
        return None if d >= distance else float(np.sum(np.hypot(*np.diff(path[:k + 1], axis=0).T)))

    def b_ahead(pa: np.ndarray, pb: np.ndarray, at_start: bool) -> Optional[bool]:  # at the starts or the goals
        x = on(a, pb)  # b's point along a
        if x is not None:
            return x > 0.5 * distance if at_start else x > polyline_end(a) - 0.5 * distance
        y = on(b, pa)  # a's point along b
        if y is not None:
            return y < 0.5 * distance if at_start else y < polyline_end(b) - 0.5 * distance
        return None

    first, last = b_ahead(a[0], b[0], True), b_ahead(a[-1], b[-1], False)
    if first is None or last is None or first == last or math.dist(a[-1], b[-1]) < distance:
        return None
    way, width, aside = got
    return (f"the two follow one another along {way}, too narrow to pass (about {width:.2f} m wide for their "
            f"centres, {distance:.2f} m needed side by side), and must change order along it: the one behind at the "
            f"start has its goal beyond the other's" + ("; " if aside.startswith("nowhere") else ", ") + aside)
