"""Keep right: a path shifted sideways into its own lane, so that robots meeting head-on pass each other.

Prioritised planning keeps the first robot on its own (shortest) path; a robot meeting it head-on
in a corridor then waits at the end for it to pass. When every robot keeps to the right of its own
path by half the required distance, two robots meeting head-on are a full distance apart and pass
without waiting (as people do). The caller builds the shifted paths through these via points with
its own smoothing and exact clearance check (a lane that would touch a wall is not used).

Plain numpy: no ROS. Lengths in metres.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np


def right_lane(xy: np.ndarray, offset: float, taper: float, spacing: float = 0.25):
    """Via points (M, 2) [m] along ``xy`` (K, 2) shifted ``offset`` [m] to its right, from ``taper`` [m]
    after its start to ``taper`` before its goal, every ``spacing`` [m]; None when the path is too short."""
    got = _along(xy, taper, spacing)
    return None if got is None else got[0] + offset * got[1]


def clipped_lane(xy: np.ndarray, offset: float, taper: float, points_free: Callable, segments_free: Callable,
                 spacing: float = 0.25, ramp: float = 0.25, rounds: int = 12, max_turn: float = math.radians(30.0),
                 rejoin: bool = False):
    """:func:`right_lane` where the walls allow: each via point shifted ``offset`` [m] to the right, or by the
    largest part of it that is free (to 1 %), then evened out: the shift changes by at most ``ramp`` of the offset
    from one via point to the next and is the smallest within two via points either side (a lane that follows a
    wall it is clipped to does not zigzag); a via point whose legs are not free is shifted half as much, and so on
    (``rounds`` times at most; ``points_free(P (n, 2)) -> (n,) bool``, ``segments_free(A, B) -> (n,) bool``: a
    robot's safe model's). A via point shifted less than 5 % of the offset stays on the path, and there the lane is
    the path ``xy`` (K, 2) [m] itself, sample for sample: a path that hugs a wall's corner keeps right along the rest
    of it. A shifted via point where the lane would turn by more than ``max_turn`` [rad] (shifted into a tight turn
    of the path) is left out, and so is the next one that then turns so, and so on. Its legs are not checked
    again: the reference's exact check decides (a leg along a wall within the safe model's margin passes it; a run
    of via points left out across a tight bend can leave a leg through an obstacle: a 100 m map's lane once had a
    21 m one). With ``rejoin``, such via points are put back on the path instead, and more of their neighbours each
    round, the shifts beside them evened out again and their legs checked again, until no shifted via point turns
    by more than ``max_turn`` (``rounds`` times at most). Via points (M, 2) [m] (the start and goal not among them),
    or None when the path is too short or no via point is shifted at all. A negative ``offset`` keeps left."""
    got = _along(xy, taper, spacing)
    if got is None:
        return None
    base, right, at, s, dense = got
    ends = np.vstack([dense[:1], base, dense[-1:]])
    normal = np.vstack([[0.0, 0.0], right, [0.0, 0.0]]) * offset
    lo, hi = np.zeros(len(ends)), np.ones(len(ends))  # the largest free part of the shift, by bisection
    full = points_free(ends + normal)
    lo[full] = 1.0
    for _ in range(7):
        mid = 0.5 * (lo + hi)
        ok = points_free(ends + mid[:, None] * normal)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    on_path = np.zeros(len(lo), dtype=bool)  # via points put back on the path (sharp turns)
    for k in range(rounds):
        part = _evened(np.where(on_path, 0.0, lo), ends, normal, ramp, rounds, points_free, segments_free)
        if part is None or not np.any(part > 0.0):
            return None
        pts, shifted, source = _lane_points(ends + part[:, None] * normal, part, at, s, dense)
        if not rejoin:  # the sharp ones left out
            keep = _without_sharp_turns(pts, shifted, max_turn)
            return pts[keep][1:-1] if shifted[keep].any() else None
        sharp = source[_sharp_turns(pts, max_turn) & shifted]
        if not len(sharp):
            return pts[1:-1]
        # back on the path, with k more via points either side each round (the ramp evens out the shifts beside
        # them: a tight turn is left a little wider each time)
        near = (sharp[:, None] + np.arange(-k, k + 1)[None, :]).ravel()
        on_path[np.clip(near, 0, len(part) - 1)] = True
    return None


def _evened(part: np.ndarray, ends: np.ndarray, normal: np.ndarray, ramp: float, rounds: int, points_free: Callable,
            segments_free: Callable):
    """The shifts ``part`` (fractions (N,) of the offset ``normal`` (N, 2) [m] at the via points ``ends`` (N, 2) [m],
    the path's start and goal first and last) evened out and halved where a point or leg is not free (see
    :func:`clipped_lane`); None when ``rounds`` halvings do not free it."""
    part = part.copy()
    part[0] = part[-1] = 0.0
    for _ in range(rounds):
        for _ in range(len(part)):  # the ramp: at most ``ramp`` more than a neighbour
            limited = np.minimum(part, np.minimum(np.roll(part, 1), np.roll(part, -1)) + ramp)
            limited[0] = limited[-1] = 0.0
            if np.array_equal(limited, part):
                break
            part = limited
        window = np.vstack([np.roll(part, k) for k in (-2, -1, 0, 1, 2)])
        part = window.min(axis=0) if len(part) > 4 else part
        part[0] = part[-1] = 0.0
        part[part < 0.05] = 0.0
        moved = part > 0.0
        chain = ends + part[:, None] * normal
        worse = np.zeros(len(chain), dtype=bool)
        worse[moved] = ~points_free(chain[moved])
        legs = moved[:-1] | moved[1:]  # (legs between two points left on the path are the path's own)
        blocked = np.zeros(len(chain) - 1, dtype=bool)
        blocked[legs] = ~segments_free(chain[:-1][legs], chain[1:][legs])
        worse[:-1] |= blocked
        worse[1:] |= blocked
        worse &= moved
        if not worse.any():
            return part
        part = np.where(worse, 0.5 * part, part)
    return None


def _lane_points(chain: np.ndarray, part: np.ndarray, at: np.ndarray, s: np.ndarray, dense: np.ndarray) -> tuple:
    """The lane through the via points ``chain`` (N, 2) [m] shifted by ``part`` (N,) (0: on the path): the points
    (P, 2) [m] from the path's start to its goal, where a via point left on the path brings the path's samples
    ``dense`` (K, 2) [m] (arc lengths ``s`` (K,) [m]) since the last via point (the via points' arc lengths ``at``
    (N - 2,) [m]); whether each is a shifted via point (P,) bool, and its index into ``chain`` (P,) int (-1 for the
    path's samples)."""
    pts, shifted, source = [dense[:1]], [False], [-1]
    for j in range(1, len(chain) - 1):
        if part[j] > 0.0:
            pts.append(chain[j][None])
            shifted.append(True)
            source.append(j)
        elif part[j - 1] > 0.0:  # from a shifted via point back onto the path: a whole leg to it
            pts.append(chain[j][None])
            shifted.append(False)
            source.append(-1)
        else:  # a via point left on the path: the path's samples since the last one
            got = dense[(s > (at[j - 2] if j >= 2 else 0.0)) & (s <= at[j - 1])]
            pts.append(got)
            shifted += [False] * len(got)
            source += [-1] * len(got)
    pts.append(dense[-1:])
    shifted.append(False)
    source.append(-1)
    return np.vstack(pts), np.array(shifted, dtype=bool), np.array(source, dtype=np.int64)


def _without_sharp_turns(pts: np.ndarray, shifted: np.ndarray, max_turn: float) -> np.ndarray:
    """(P,) bool: the points of the lane ``pts`` (P, 2) [m] kept when its ``shifted`` (P,) points where it turns by
    more than ``max_turn`` [rad] are left out, one round after another until none is left."""
    keep = np.ones(len(pts), dtype=bool)
    while True:
        idx = np.flatnonzero(keep)
        sharp = _sharp_turns(pts[idx], max_turn) & shifted[idx]
        if not sharp.any():
            return keep
        keep[idx[sharp]] = False


def _sharp_turns(pts: np.ndarray, max_turn: float) -> np.ndarray:
    """(P,) bool: the points of the polyline ``pts`` (P, 2) [m] where it turns by more than ``max_turn`` [rad] (not
    its ends)."""
    d = np.diff(pts, axis=0)
    n = np.maximum(np.hypot(*d.T), 1e-12)
    cos = np.einsum("ij,ij->i", d[:-1], d[1:]) / (n[:-1] * n[1:])
    return np.concatenate([[False], cos < math.cos(max_turn), [False]])


def _along(xy: np.ndarray, taper: float, spacing: float):
    """Points (M, 2) [m] along ``xy`` every ``spacing`` [m] from ``taper`` after its start to ``taper`` before its
    goal, the unit normals to their right (M, 2), their arc lengths (M,) [m], and the arc lengths (K',) [m] of the
    samples of ``xy`` (K', 2) left after dropping repeated ones; None when the path is too short."""
    xy = np.asarray(xy, dtype=float)
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(s[-1])
    if length < 2.0 * taper + spacing:
        return None
    keep = np.concatenate([[True], seg > 1e-12])
    s, xy = s[keep], xy[keep]
    at = np.append(np.arange(taper, length - taper, spacing), length - taper)
    px, py = np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])
    h = 1e-3 * max(length, 1.0)
    dx = np.interp(at + h, s, xy[:, 0]) - np.interp(at - h, s, xy[:, 0])
    dy = np.interp(at + h, s, xy[:, 1]) - np.interp(at - h, s, xy[:, 1])
    norm = np.maximum(np.hypot(dx, dy), 1e-12)
    right = np.column_stack([dy / norm, -dx / norm])
    return np.column_stack([px, py]), right, at, s, xy


def lane_offset(distance: float, margin: float = 0.05) -> float:
    """Sideways shift [m] of each robot so that two meeting head-on are ``distance`` + ``margin`` apart."""
    return 0.5 * (distance + margin)
