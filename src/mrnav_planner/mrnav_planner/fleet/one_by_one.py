"""The fleet plan's last pass: robots placed again one by one, alone, against all the others.

Prioritised planning and the neighbourhood search (:mod:`.neighbourhood`) place every robot among
robots placed *before* it; the robots placed after it then move, and where a robot waited for a
motion that has since changed, its wait can outlast its reason. So once the plan is made, each robot
that arrives after its solo duration is placed again alone against every other robot's final motion
(kept fixed), the latest arrival first: the last to arrive gets the makespan's robot's way through
the fleet as it finally is. A robot more than ``search_late`` [s] late also tries detours with
quarter-orbit legs (:attr:`.coordination.Settings.search_late`; otherwise only via points reached by
straight legs): the costly search is spent where a robot waits longest. A new motion is kept only
when the plan gets better (:func:`.neighbourhood.better`: neither the makespan nor the sum of arrivals
grows, one shrinks) and passes the exact separation check against every other robot; after a kept
one, the robots that pass near the motion it replaced are tried again (the room it left may let
them through). At most ``rounds`` placements per robot in all, so the pass depends on the plan and
its counts only, never on wall time.

Plain numpy in, plain numpy out: no ROS. Times in samples of T, lengths in metres.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from mrnav_planner.fleet.coordination import Coordinator, Placed
from mrnav_planner.fleet.neighbourhood import better, fleet_cost, separated


@dataclass(frozen=True)
class Result:
    """What :func:`improve` did: the plan (``placed`` per robot index), ``placements`` tried, ``kept`` (those
    that improved the plan) and the fleet costs (makespan, sum of arrivals) [samples] ``before`` and ``after``."""

    placed: list
    placements: int
    kept: int
    before: tuple
    after: tuple


def _near(old: np.ndarray, motions: Sequence[np.ndarray], reach: float) -> list:
    """Indices of ``motions`` ((K, 2) [m] each) with a sample within ``reach`` [m] of a sample of ``old`` (M, 2)."""
    tree = cKDTree(old)
    return [j for j, xy in enumerate(motions)
            if np.isfinite(tree.query(xy, k=1, distance_upper_bound=reach)[0]).any()]


def improve(coord: Coordinator, placed: Sequence[Placed], rounds: int, search_late: float) -> Result:
    """The last pass over the fleet plan ``placed`` (see the module docstring).

    Parameters
    ----------
    coord : Coordinator
        The fleet's coordinator (its first choices, detour builder and settings place the robots again).
    placed : sequence of Placed
        A complete fleet plan that keeps the robots apart, one per robot index.
    rounds : int
        Placements per robot at most (0: the plan is returned as given).
    search_late : float
        A robot arriving more than this [s] after its solo duration also tries quarter-orbit detour legs
        (0: never; only via points reached by straight legs).

    Returns
    -------
    Result; its plan is never worse than ``placed`` by makespan or by sum of arrivals.
    """
    placed = list(placed)
    n = len(placed)
    start = cost = fleet_cost(placed)
    base = coord.cfg
    searched = dataclasses.replace(base, search_late=search_late) if search_late > 0 else base
    solo = np.array([coord.solo_samples(i) for i in range(n)])
    tried: set = set()
    count = kept = 0
    meeting, coord.meeting = coord.meeting, True  # detours beside where a waiting robot would meet another
    try:
        while count < rounds * n and not coord.past_deadline():
            arrival = np.array([len(p.xy) - 1 for p in placed])
            waiting = [int(i) for i in np.argsort(-arrival, kind="stable") if arrival[i] > solo[i] and int(i) not in tried]
            if not waiting:
                break
            i = waiting[0]
            tried.add(i)
            count += 1
            others = [placed[j].xy for j in range(n) if j != i]
            # (placed afresh, not from the coordinator's memo: its placements were made with the base settings)
            coord.cfg = searched if (arrival[i] - solo[i]) * base.dt > search_late else base
            try:
                got = coord.place(i, others, np.array([xy[-1] for xy in others]), before=int(arrival[i]))
            finally:
                coord.cfg = base
            coord._report(f"last pass: {count} robot(s) placed again alone, {kept} kept")
            if not isinstance(got, Placed) or len(got.xy) - 1 >= arrival[i]:
                continue
            new = list(placed)
            new[i] = got
            new_cost = fleet_cost(new)
            if not (better(new_cost, cost) and separated(new, [i], base.distance)):
                continue  # pragma: no cover - an earlier arrival among fixed robots is better and apart
            old = placed[i].xy
            placed, cost, kept = new, new_cost, kept + 1
            # the robots that pass where it was may now get through: tried again
            again = [j for j in tried if j != i]
            for k in _near(old, [placed[j].xy for j in again], 2.0 * base.distance):
                tried.discard(again[k])
    finally:
        coord.meeting = meeting
    return Result(placed=placed, placements=count, kept=kept, before=start, after=cost)
