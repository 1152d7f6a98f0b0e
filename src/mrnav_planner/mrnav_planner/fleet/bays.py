"""Bays: places beside a robot's path in a narrow way where it can wait aside while another robot passes.

In a corridor one robot wide, two robots that meet head-on get past each other only where one of them
can stand aside, a distance from the other's path: a bay, a side passage, a junction. The detours the
coordinator tries beside where two robots meet (:func:`.coordination.via_points`) miss a bay that lies
away from that place; :func:`bay_points` finds every such place along a path once, and the coordinator
tries a detour via each (its legs searched when not straight: a bay is entered round a wall's corner).

Plain numpy and the planner's safe model: no ROS. Lengths in metres.
"""
from __future__ import annotations

import numpy as np

from mrnav_planner.fleet.head_on import extents
from mrnav_planner.path.clearance import SafeModel

SPACING = 0.1  # [m] the path is looked at every this far (a bay for one robot is at least 0.3 m wide)
STEP = 0.025  # [m] resolution of the room beside the path (candidates only: the detour's exact check decides)
NARROW_REACH = 1.0  # [m] a bay is a wide place with the way narrow within this far along the path on both sides
SPARE = 0.02  # [m] a via point stands this much more than the distance beside the path


def bay_points(model: SafeModel, xy: np.ndarray, distance: float) -> list:
    """Via points (2,) [m] beside the path ``xy`` (K, 2) [m] where a robot centre can stand ``distance`` + ``SPARE``
    [m] to one side, inside the free space of ``model``, at places where the way is too narrow for two (free width
    for centres below ``distance``) within ``NARROW_REACH`` before and after: each run of such places on one side
    gives via points ``distance`` apart along it (two robots may wait in one bay), the run's middle first.

    Cheap where the path runs in the open: the width is measured only where an obstacle or wall comes within half
    the distance (elsewhere the way is at least the distance wide), and beside the rest only near a narrow place."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return []
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    if s[-1] <= 2.0 * SPACING:
        return []
    grid = np.arange(0.0, s[-1], SPACING)
    pts = np.column_stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])])
    box = model.box
    wall = np.min(np.column_stack([pts[:, 0] - box[0], box[2] - pts[:, 0], pts[:, 1] - box[1], box[3] - pts[:, 1]]),
                  axis=1)
    near = np.minimum(model.clearance_bound(pts, distance), wall) < 0.5 * distance
    if not near.any():
        return []
    d = np.gradient(pts, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    offset = distance + SPARE
    reach = offset + STEP  # (far enough to tell both: narrow, and room for a robot aside)
    maybe = np.flatnonzero(near)
    narrow = np.zeros(len(pts), dtype=bool)
    narrow[maybe] = extents(model, pts[maybe], heading[maybe], reach, STEP).sum(axis=1) < distance
    if not narrow.any():
        return []
    # narrow within NARROW_REACH behind and ahead of each place (a bay of a narrow way, not the open)
    idx = np.flatnonzero(narrow)
    at = np.arange(len(pts))
    behind = np.searchsorted(idx, at, side="right") - 1
    ahead = np.searchsorted(idx, at, side="left")
    steps = int(round(NARROW_REACH / SPACING))
    enclosed = (behind >= 0) & (at - idx[np.maximum(behind, 0)] <= steps) & \
        (ahead < len(idx)) & (idx[np.minimum(ahead, len(idx) - 1)] - at <= steps) & ~narrow
    if not enclosed.any():
        return []
    look = np.flatnonzero(enclosed)
    ext = np.zeros((len(pts), 2))
    ext[look] = extents(model, pts[look], heading[look], reach, STEP)
    normal = np.column_stack([-np.sin(heading), np.cos(heading)])  # to the left
    out = []
    for side, sign in ((0, 1.0), (1, -1.0)):
        room = enclosed & (ext[:, side] >= offset)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], room.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):  # runs a .. b - 1
            centre = 0.5 * (grid[a] + grid[b - 1])
            count = int((grid[b - 1] - grid[a]) // distance) + 1
            along = centre + distance * (np.arange(count) - 0.5 * (count - 1))
            along = along[np.argsort(np.abs(along - centre), kind="stable")]  # the middle first
            k = np.clip(np.rint(along / SPACING).astype(int), a, b - 1)  # the nearest place looked at: its normal
            at_xy = np.column_stack([np.interp(along, s, xy[:, 0]), np.interp(along, s, xy[:, 1])])
            cand = at_xy + sign * offset * normal[k]
            out += [c for c, free in zip(cand, model.points_free(cand)) if free]
    return out
