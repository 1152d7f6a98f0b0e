"""Moves planned one robot at a time, each started as early as the moves before it allow (list scheduling).

A sequence of moves (:mod:`.pebbles`' order, one robot driving while the others stand still) is valid when run
one after the other. Each move may start sooner: as soon as its robot has ended its move before and the
robots' motions scheduled so far keep clear of it, every robot standing at its last pose after its last
scheduled move. Scheduled in the sequence's order, a start always exists: once every earlier move has ended,
the robots stand where the move was planned around. Each start is checked exactly between samples
(:func:`.separation.first_conflict`); candidate starts are screened on the samples first, all at once.

No ROS. Lengths in metres, times in samples of the sample time T; a motion is (xy (K, 2) [m], yaw (K,) [rad]),
its sample k at k T from t = 0.
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from mrnav_planner.fleet.separation import first_conflict


def _at(xy: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Positions (..., 2) [m] of the motion ``xy`` (K, 2) at samples ``k`` (any shape), parked after its end."""
    return xy[np.minimum(k, len(xy) - 1)]


def _screened(motions: list, i: int, move: np.ndarray, lo: int, distance: float) -> np.ndarray:
    """Starts s >= ``lo`` [samples], ascending, at which robot ``i`` following ``move`` (L + 1, 2) from sample s
    (and standing at its end afterwards) keeps ``distance`` [m] from every other motion at every sample; the
    screen ends at the first start past every other motion's end (from there on all the others stand still)."""
    others = [m[0] for j, m in enumerate(motions) if j != i]
    horizon = max([len(o) - 1 for o in others] + [lo])
    starts = np.arange(lo, horizon + 1)
    ok = np.ones(len(starts), dtype=bool)
    tau = np.arange(len(move))
    end = move[-1]
    for o in others:
        # while it moves: sample s + tau of the other against sample tau of the move
        gap = _at(o, starts[:, None] + tau[None, :]) - move[None, :, :]
        ok &= np.all(np.einsum("stc,stc->st", gap, gap) >= distance * distance, axis=1)
        # afterwards, standing at its end: the other's samples past s + L
        near = np.flatnonzero(np.einsum("kc,kc->k", o - end, o - end) < distance * distance)
        if len(near):
            ok &= starts + len(move) - 1 >= near[-1] + 1
    return starts[ok]


def schedule(starts: Sequence[tuple], moves: Sequence[tuple], distance: float) -> Optional[list]:
    """Every robot's motion from t = 0, the ``moves`` scheduled in their order, each as early as allowed (see the
    module docstring).

    Parameters
    ----------
    starts : sequence of (xy (2,) [m], yaw [rad])
        Each robot's start pose.
    moves : sequence of (robot index, xy (L + 1, 2) [m], yaw (L + 1,) [rad])
        The moves in the order they are valid one after the other; each starts where its robot stands.
    distance : float
        [m] every pair of centres keeps at least this apart at every instant (2 radii + clearance).

    Returns
    -------
    list of (xy (K, 2), yaw (K,)) per robot, parked at its last sample after its end; None when some move keeps
    clear at no start (it does at the latest when the moves are valid one after the other).
    """
    motions = [(np.asarray(xy, dtype=float)[None].copy(), np.array([float(yaw)])) for xy, yaw in starts]
    for i, xy, yaw in moves:
        xy, yaw = np.asarray(xy, dtype=float), np.asarray(yaw, dtype=float)
        mine, mine_yaw = motions[i]
        lo = len(mine) - 1  # its last sample: it stands there until the move starts
        others = [m[0] for j, m in enumerate(motions) if j != i]
        chosen = None
        for s in _screened(motions, i, xy, lo, distance).tolist() + [None]:
            if s is None:  # past the screen's end (every other motion ended): the first start that keeps clear
                s = max([len(o) - 1 for o in others] + [lo]) + 1
                tries = range(s, s + len(xy) + max(len(o) for o in others) + 1)
            else:
                tries = (s,)
            for t in tries:
                hold = t - lo
                cand = np.vstack([mine, np.repeat(mine[-1:], hold, axis=0), xy[1:]])
                if first_conflict(cand, others, distance) is None:
                    chosen = (cand, np.concatenate([mine_yaw, np.repeat(mine_yaw[-1:], hold), yaw[1:]]))
                    break
            if chosen is not None:
                break
        if chosen is None:
            return None
        motions[i] = chosen
    return motions
