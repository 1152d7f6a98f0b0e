"""The fleet plan's timings, last: each slowed robot re-timed along its path against the others' final motions.

Velocity tuning (:mod:`.velocity_tuning`) reads its timing back as fast as allowed at every sample:
the robot drives up to where it must give way and waits there. Behind a slower robot that is a
saw-tooth: it catches the slower one up at full acceleration, brakes, and catches it up again (a
robot of 0.5 m/s behind one of 0.08 m/s in a corridor swung between 0.025 and 0.125 m/s every
2.5 s for 90 s). And a robot's timing was made against the robots placed before it, whose motions
the later search may have changed: in a 50-robot room one robot stood 49 s for a robot that had long
passed, arriving 34 s later than its own path allowed among the others' final motions.

So once the plan is made, every robot whose motion came from a tuning, the latest arrival first, is
tuned again along the same path against every other robot's final motion (kept fixed), no later
than it arrives now, and read back steady (:func:`.velocity_tuning._steady`: the level nearest the
mean speed that keeps up with the fastest timing a few seconds ahead). The new motion is kept when
it passes the exact separation check against every other robot and arrives earlier, or as early and
changes speed less in all (:func:`speed_variation`). No other robot moves, so the plan's makespan and
sum of arrivals never grow. Here a detour slowed at a tight turn may drive at the top speed level wherever its cap
holds only the solo timing's cruise (``cruise_top``, see :class:`.velocity_tuning.Stations`): elsewhere it runs a
level lower along its whole length, and allowing the top level in the placements themselves moved the plans at
random (the faster detours change which plan the search ends in). After a sweep in which some robot arrives earlier, the robots are swept
once more (the room it left may let others through), up to a given number of sweeps.

Plain numpy in, plain numpy out: no ROS. Times in samples of T, lengths in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from mrnav_planner.fleet.coordination import Coordinator, Placed, clear_of
from mrnav_planner.fleet.neighbourhood import fleet_cost
from mrnav_planner.fleet.velocity_tuning import SweepTooLarge, Tuned

GAIN = 1e-6
"""[m/s] a motion arriving as early is kept only when it changes speed by at least this much less in all."""

@dataclass(frozen=True)
class Result:
    """What :func:`improve` did: the plan (``placed`` per robot index), re-timings ``tried``, those ``kept`` and of
    them ``earlier`` (arriving earlier), the fleet costs (makespan, sum of arrivals) [samples] ``before`` and
    ``after``, and the plan's summed :func:`speed_variation` [m/s] ``variation_before`` and ``variation_after``."""

    placed: list
    tried: int
    kept: int
    earlier: int
    before: tuple
    after: tuple
    variation_before: float
    variation_after: float


def speed_variation(xy: np.ndarray, dt: float) -> float:
    """Total variation [m/s] of the speed along a motion ``xy`` (K, 2) [m] sampled every ``dt`` [s]: the sum of
    the changes of speed from one sample to the next, speeding up and slowing down alike."""
    v = np.hypot(*np.diff(np.asarray(xy, dtype=float), axis=0).T) / dt
    return float(np.abs(np.diff(v)).sum())


def steadier(coord: Coordinator, i: int, placed: Placed, others: Sequence[np.ndarray], window: int) -> Optional[Placed]:
    """Robot ``i``'s motion ``placed`` (a tuned one) tuned again along its path against ``others`` (each (K_j, 2) [m]
    from t = 0, parked at its end), the earliest timing no later than it arrives, read back steady looking
    ``window`` samples ahead (0: as fast as allowed); None unless that keeps ``coord.cfg.distance`` from every
    other robot (exact) and arrives earlier, or as early and changes speed less in all (:func:`speed_variation`,
    by ``GAIN`` at least). A :class:`.TurningCoordinator` gives it its turns in place back."""
    if placed.xy is placed.option.solo_xy:
        return None
    dt = coord.cfg.dt
    arrival = len(placed.xy) - 1
    try:
        res = coord._tune(placed.option, list(others), arrival, give_up=True, hold=max(int(window), 0),
                          cruise_top=True)
    except SweepTooLarge:  # (too large for memory: the motion in hand is kept)
        return None
    if not isinstance(res, Tuned):
        return None  # (its motion keeps the exact distance, not always the tuning's margin as well)
    turns_of = getattr(coord, "turns_of", None)
    xy, yaw, delayed = turns_of(i, res.xy, res.yaw) if turns_of is not None else (res.xy, res.yaw, 0)
    if len(xy) - 1 > arrival or (delayed and not clear_of(xy, others, coord.cfg.distance)):
        return None
    if len(xy) - 1 == arrival and speed_variation(xy, dt) > speed_variation(placed.xy, dt) - GAIN:
        return None
    return Placed(xy, yaw, placed.option, res.waited + delayed, placed.notes)


def improve(coord: Coordinator, placed: Sequence[Placed], window: int, sweeps: int = 2) -> Result:
    """Each robot of the fleet plan ``placed`` whose motion is a tuned one (not its option's solo timing), the
    latest arrival first, re-timed :func:`steadier` against all the others (see the module docstring).

    Parameters
    ----------
    coord : Coordinator
        The fleet's coordinator (its station profiles and settings; a :class:`.TurningCoordinator` gives the new
        motion its turns in place back).
    placed : sequence of Placed
        A complete fleet plan that keeps the robots apart, one per robot index.
    window : int
        Samples the steady read-back looks ahead (0: the fastest timing, kept only where it arrives earlier).
    sweeps : int
        Sweeps over the robots at most (0: the plan is returned as given); another only after one in which some
        robot arrives earlier.

    Returns
    -------
    Result; its plan is never worse than ``placed`` by makespan or by sum of arrivals.
    """
    placed = list(placed)
    dt = coord.cfg.dt
    start = fleet_cost(placed)
    was = sum(speed_variation(p.xy, dt) for p in placed)
    tried = kept = earlier = 0
    for _sweep in range(max(int(sweeps), 0)):
        sooner = False
        for i in sorted(range(len(placed)), key=lambda j: -len(placed[j].xy)):  # (stable: robot order on a tie)
            p = placed[i]
            if p.xy is p.option.solo_xy or coord.past_deadline():  # (past coordination_time_limit: kept as it is)
                continue
            tried += 1
            got = steadier(coord, i, p, [q.xy for j, q in enumerate(placed) if j != i], window)
            if got is not None:
                sooner |= len(got.xy) < len(p.xy)
                earlier += len(got.xy) < len(p.xy)
                placed[i] = got
                kept += 1
        if not sooner:
            break
    return Result(placed=placed, tried=tried, kept=kept, earlier=earlier, before=start, after=fleet_cost(placed),
                  variation_before=was, variation_after=sum(speed_variation(p.xy, dt) for p in placed))
