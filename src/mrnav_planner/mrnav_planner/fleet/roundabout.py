"""Roundabouts: robots whose paths all meet at one place pass it on the same side, on a ring.

When several robots' paths cross at one place (antipodal circle swaps are the extreme case) a
priority planner makes them queue through it one by one. Passing the place on the right, each
through a via point on a ring of radius ``r`` around it, the robots stream round it instead: if
they also drive at the same time, the fleet stays rotationally symmetric and two of ``k`` robots
on the ring are at least ``2 r sin(pi / k)`` apart, so ``r >= distance / (2 sin(pi / k))`` needs no
waiting at all. The caller builds and checks the paths through the via points (obstacles, clearance)
and coordinates them like any other option; this module only finds the place and the via points.

Plain numpy: no ROS. Lengths in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class Hub:
    """A place ``centre`` (2,) [m] that the paths of ``robots`` (indices) pass within ``reach`` [m]."""

    centre: np.ndarray
    robots: tuple
    reach: float


def find_hub(paths: Sequence[np.ndarray], distance: float, min_robots: int = 4) -> "Hub | None":
    """The place most robots' paths pass through (cells of ``distance`` [m]), if ``min_robots`` or more do.

    ``paths`` are (K_i, 2) polylines [m] sampled densely (the solo references).
    """
    cell = distance
    owners: dict = {}
    for i, xy in enumerate(paths):
        keys = set(map(tuple, np.floor(np.asarray(xy) / cell).astype(int)))
        for key in keys:
            owners.setdefault(key, set()).add(i)
    if not owners:
        return None
    key, who = max(owners.items(), key=lambda kv: len(kv[1]))
    if len(who) < min_robots:
        return None
    pts = np.vstack([np.asarray(paths[i])[np.all(np.floor(np.asarray(paths[i]) / cell).astype(int) == key, axis=1)]
                     for i in who])
    centre = pts.mean(axis=0)
    for _ in range(8):  # the point nearest to all of them: mean of each path's point closest to it
        centre = np.mean([np.asarray(paths[i])[int(np.argmin(np.hypot(*(np.asarray(paths[i]) - centre).T)))]
                          for i in who], axis=0)
    reach = 2.0 * distance
    near = tuple(i for i, xy in enumerate(paths) if float(np.min(np.hypot(*(np.asarray(xy) - centre).T))) < reach)
    if len(near) < min_robots:
        return None
    return Hub(centre=centre, robots=near, reach=reach)


def ring_radius(distance: float, robots: int, margin: float = 0.05) -> float:
    """Smallest ring radius [m] keeping ``robots`` evenly spread robots ``distance`` + ``margin`` apart."""
    return (distance + margin) / (2.0 * math.sin(math.pi / max(robots, 2)))


def ring_vias(start: np.ndarray, goal: np.ndarray, hub: Hub, radius: float, step: float = 0.2):
    """Via points (M, 2) [m] from ``start`` to ``goal`` round the hub counter-clockwise on the ring of
    ``radius`` (the hub on the robot's left, i.e. passed on the right): the tangent point from the start,
    points every ``step`` rad along the ring, the tangent point towards the goal. None when the start or
    the goal lies inside the ring."""
    c = hub.centre
    ds, dg = np.asarray(start, float) - c, np.asarray(goal, float) - c
    rs, rg = float(np.hypot(*ds)), float(np.hypot(*dg))
    if rs <= radius * 1.05 or rg <= radius * 1.05:
        return None
    a_in = math.atan2(ds[1], ds[0]) + math.acos(radius / rs)
    a_out = math.atan2(dg[1], dg[0]) - math.acos(radius / rg)
    sweep = (a_out - a_in) % (2.0 * math.pi)
    if sweep > math.pi:  # the goal is reached sooner straight: no arc, only the two tangent points meet
        return None
    k = max(int(math.ceil(sweep / step)), 1)
    ang = a_in + np.linspace(0.0, sweep, k + 1)
    return c + radius * np.column_stack([np.cos(ang), np.sin(ang)])
