"""Keep right: a path shifted sideways into its own lane, so that robots meeting head-on pass each other.

Prioritised planning keeps the first robot on its own (shortest) path; a robot meeting it head-on
in a corridor then waits at the end for it to pass. When every robot keeps to the right of its own
path by half the required distance, two robots meeting head-on are a full distance apart and pass
without waiting (as people do). The caller builds the shifted paths through these via points with
its own smoothing and exact clearance check (a lane that would touch a wall is not used).

Plain numpy: no ROS. Lengths in metres.
"""
from __future__ import annotations

import numpy as np


def right_lane(xy: np.ndarray, offset: float, taper: float, spacing: float = 0.25):
    """Via points (M, 2) [m] along ``xy`` (K, 2) shifted ``offset`` [m] to its right, from ``taper`` [m]
    after its start to ``taper`` before its goal, every ``spacing`` [m]; None when the path is too short."""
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
    return np.column_stack([px, py]) + offset * right


def lane_offset(distance: float, margin: float = 0.05) -> float:
    """Sideways shift [m] of each robot so that two meeting head-on are ``distance`` + ``margin`` apart."""
    return 0.5 * (distance + margin)
