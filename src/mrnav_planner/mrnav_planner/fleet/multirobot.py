"""Several robots in time: separation of timed references by prioritised start delays.

A robot with start delay ``d`` (an integer number of samples) waits at its
start until ``d``, follows its timed reference, then stays at its goal. Two
robots are *apart* when the distance between their centres never drops below
``2 * radius + clearance``; between samples positions are taken as moving
linearly (the distance on each interval is computed exactly for that motion).

Robots are taken in priority order. Each one gets the smallest delay, in
steps of ``delay_step``, for which it is apart from every robot already
placed. The caller (:mod:`.start_delays`) re-plans a robot around the
other robots' parked positions when no delay up to ``max_delay`` works.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from mrnav_sim.model.geometry import point_segment_distance


def positions(xy: np.ndarray, delay: int, horizon: int) -> np.ndarray:
    """Positions (horizon, 2) [m] at samples 0..horizon-1 of a robot with ``delay`` samples of waiting."""
    k = np.clip(np.arange(horizon) - delay, 0, len(xy) - 1)
    return xy[k]


def min_separation(xy_a: np.ndarray, delay_a: int, xy_b: np.ndarray, delay_b: int) -> tuple[float, int]:
    """Smallest centre distance [m] of two timed robots and the sample index where it occurs."""
    horizon = max(delay_a + len(xy_a), delay_b + len(xy_b)) + 1
    rel = positions(xy_a, delay_a, horizon) - positions(xy_b, delay_b, horizon)
    d = point_segment_distance(np.zeros_like(rel[:-1]), rel[:-1], rel[1:])
    k = int(np.argmin(d))
    return float(d[k]), k


def required_separation(xy_a: np.ndarray, xy_b: np.ndarray, distance: float) -> float:
    """``distance`` [m], lowered only when the two starts, or the two goals, are closer (then 1 mm below them): a
    pair standing there together cannot be kept farther apart by any timing (the schema keeps starts, and goals,
    2 radii + clearance apart, so only a scenario built without it does). One robot's start and the other's goal
    may coincide (a swap): they are not occupied at once unless the robots collide, so the full distance holds
    there (lowering it to 1 mm below their distance let a swap's robots drive through each other)."""
    parked = min(float(np.hypot(*(xy_a[0] - xy_b[0]))), float(np.hypot(*(xy_a[-1] - xy_b[-1]))))
    return min(distance, parked - 1e-3)


def assign_delays(refs: Sequence[np.ndarray], order: Sequence[int], distance: float, step: int,
                  max_delay: int) -> tuple[list[int], list[tuple[int, int, float]]]:
    """Smallest delays (samples) in priority ``order`` keeping every pair apart.

    Returns
    -------
    delays : list of int, one per robot (index as in ``refs``)
    failures : list of (robot, blocking robot, closest distance [m]) for robots with no valid delay
        (such a robot keeps delay 0 and must be re-planned).
    """
    delays = [0] * len(refs)
    placed: list[int] = []
    failures = []
    for i in order:
        worst = None
        for d in range(0, max_delay + 1, max(step, 1)):
            clash = None
            for j in placed:
                need = required_separation(refs[i], refs[j], distance)
                sep, _ = min_separation(refs[i], d, refs[j], delays[j])
                if sep < need:
                    clash = (j, sep)
                    break
            if clash is None:
                delays[i] = d
                break
            worst = clash
        else:
            failures.append((i, worst[0], worst[1]))  # type: ignore[index]
        placed.append(i)
    return delays, failures
