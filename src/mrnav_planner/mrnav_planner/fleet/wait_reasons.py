"""Whom a robot waits for: the robot it would meet had it left its wait a little earlier.

A velocity-tuned motion leaves a wait as early as the robots planned before it allow, so the motion that leaves
``lead`` samples earlier (the wait shortened by ``lead`` samples, everything after it shifted as much) comes
within the required distance of the robot it gave way to. That robot is the wait's reason as the plan shows it:
the last one it let pass (a long wait may have let several pass before). Read from the finished plan alone, with
the exact separation check (:func:`.separation.first_conflict`).

Plain numpy: no ROS. Positions in metres, times in samples of T.
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from mrnav_planner.fleet.separation import first_conflict


def stops(xy: np.ndarray, dt: float, min_wait: float = 0.5) -> list:
    """(first, last) samples of every stop of ``xy`` (K, 2) [m] of at least ``min_wait`` [s] before its last motion
    (its start included): the robot stands still from sample ``first`` to ``last``; in time order."""
    moving = np.hypot(*np.diff(xy, axis=0).T) > 1e-9
    if not moving.any():
        return []
    last = int(np.flatnonzero(moving)[-1])
    out, k = [], 0
    while k <= last:
        if not moving[k]:
            j = k
            while j <= last and not moving[j]:
                j += 1
            if (j - k) * dt >= min_wait:
                out.append((k, j))
            k = j
        else:
            k += 1
    return out


def waited_for(xy: np.ndarray, others: Sequence[np.ndarray], start: int, end: int, distance: float,
               lead: int = 10) -> Optional[int]:
    """Index into ``others`` of the robot that the robot of ``xy`` (K, 2) [m] waits for at samples ``start`` ..
    ``end`` (it stands still there), or None when leaving even at the wait's start meets nobody.

    It leaves ``lead`` samples earlier first, then twice, four times as early and so on, up to the whole wait:
    the first robot met names the reason (a wait can end a little later than its reason alone needs: the
    tuning keeps a margin above ``distance``, and a speed held steady leaves as late as its timing allows).

    ``others``: the other robots' motions (each (K_j, 2) [m], sampled every T from t = 0, parked at its end);
    ``distance`` [m]: the required centre distance (2 radii + clearance).
    """
    whole = end - start
    lead = min(max(int(lead), 1), whole)
    while lead > 0:
        earlier = np.vstack([xy[:end - lead + 1], xy[end + 1:]])
        k = first_conflict(earlier, others, distance)
        if k is not None:
            hits = [j for j, o in enumerate(others) if first_conflict(earlier, [o], distance) == k]
            return hits[0] if hits else None
        lead = 0 if lead == whole else min(2 * lead, whole)
    return None
