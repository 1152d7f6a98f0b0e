"""Fleets whose goals are other robots' starts, planned in two phases: step aside first, then drive.

Prioritised planning, and revised prioritised planning too (complete only on well-formed instances,
where every robot has a path that keeps clear of the others' starts and goals), can fail where robots
must leave their starts before others can reach their goals there and the way out is shared: five
pairs of robots swapping places through one doorway, a tight grid mirrored in place. Such a fleet can
still be solved in two phases:

1. every robot whose start lies within ``reach`` of another robot's goal (a *blocking* start) drives to
   the nearest free place: at least ``reach`` from every goal, every start and every other place, clear
   of obstacles and walls (where the phases fail from those, one out of the other robots' ways too: see
   :func:`free_places`); the other robots stay where they are (each one's goal is its start);
2. every robot drives to its goal from there: a fleet whose goals are all free at its start.

In a narrow way the first phase may instead send one or two robots into a *bay* (:mod:`.bays`) to wait there
while the others pass in the second (:func:`bay_places`): a robot that must let several robots by (three robots
in a corridor with one bay: one waits in it for two, or two wait in it side by side for the third), which no
priority order of one phase places (the robot placed first never waits for those placed after it).

Each phase is a whole fleet plan of the planner; the references are joined at the first phase's last
arrival, every robot at rest then (:func:`join`). This module chooses the places, makes the two phases'
scenarios and joins the motions; :func:`mrnav_planner.planner.plan` runs it when a fleet cannot be
placed otherwise (parameter ``step_aside``). A robot with no free place within ``RINGS[-1]`` x ``reach`` of
its start, or a phase that cannot be planned, leaves the fleet unplanned (exit 3, with both reasons).

No ROS: scenarios and the planner's obstacle model in, scenarios, places and numpy arrays out. Lengths in
metres, angles in radians, times in samples of T.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from mrnav_sim.model.scenario import Scenario

from mrnav_planner.path.clearance import SafeModel

# rings of candidate places round a blocking start, in multiples of the reach, and directions per ring
RINGS = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0)
DIRECTIONS = 24
REACH_EXTRA = 0.05  # [m] a blocking start, and a place's distance from goals and starts: 2 radii + clearance + this
TURN_THRESHOLD = 0.05  # [rad] in the second phase, a robot facing more than this off its path turns in place first
SLACK = 0.02  # [m] a place keeps this much more than the safety radius (and margin) from obstacles and walls


def blocking_starts(scn: Scenario, reach: float) -> list:
    """Robots (scenario indices) whose start lies within ``reach`` [m] of another robot's goal."""
    goals = np.array([r.goal for r in scn.robots], dtype=float)
    out = []
    for i, r in enumerate(scn.robots):
        d = np.hypot(*(goals - np.asarray(r.start, dtype=float)).T)
        d[i] = math.inf
        if (d < reach).any():
            out.append(i)
    return out


def free_places(scn: Scenario, model: SafeModel, robots: Sequence[int], reach: float,
                paths: Optional[Sequence[np.ndarray]] = None) -> "dict | str":
    """A place (x, y) [m] for each robot of ``robots`` (chosen in that order), the nearest free one to its start:
    at least ``reach`` [m] from every robot's goal (its own included: a robot whose goal is free drives there in the
    second phase anyway), from every other robot's start and from the places already chosen, and inside the free
    space of ``model``
    (the workspace shrunk and the obstacles grown by the safety radius and margin) with ``SLACK`` to spare.
    Candidates lie on rings round the start (``RINGS`` x ``reach``, ``DIRECTIONS`` each); among those of one
    ring, the one that lengthens the way start -> place -> goal least. With ``paths`` (each robot's solo path,
    (K, 2) [m] in scenario order), a place at least ``reach`` from every other robot's path wins on any ring over
    one on the nearest ring that lies in another robot's way (a robot stepping aside into the mouth of the
    corridor the other robot comes through would block it there); only where no ring has one is the nearest
    ring's kept. The name of the first robot that has no place instead, if one has none."""
    starts = np.array([r.start for r in scn.robots], dtype=float)
    goals = np.array([r.goal for r in scn.robots], dtype=float)
    moving = set(robots)
    taken = [starts[j] for j in range(len(starts)) if j not in moving]
    ang = 2.0 * math.pi * np.arange(DIRECTIONS) / DIRECTIONS
    unit = np.column_stack([np.cos(ang), np.sin(ang)])
    out: dict = {}
    for i in robots:
        s, g = starts[i], goals[i]
        fixed = np.array(list(goals) + taken + [starts[j] for j in moving if j != i] + list(out.values()))
        ways = [] if paths is None else [np.asarray(p, dtype=float) for j, p in enumerate(paths) if j != i]
        nearest = None  # the nearest ring's place (in another robot's way), kept where no ring has one out of it
        for ring in RINGS:
            cand = s + ring * reach * unit
            ok = model.points_free(cand) & (model.clearance_bound(cand, SLACK + 1.0) >= SLACK)
            if len(fixed):
                d = np.hypot(cand[:, None, 0] - fixed[None, :, 0], cand[:, None, 1] - fixed[None, :, 1])
                ok &= d.min(axis=1) >= reach
            if not ok.any():
                continue
            extra = np.where(ok, np.hypot(*(cand - s).T) + np.hypot(*(g - cand).T), math.inf)
            clear = np.ones(len(cand), dtype=bool)
            for w in ways:
                clear &= np.hypot(cand[:, None, 0] - w[None, :, 0], cand[:, None, 1] - w[None, :, 1]).min(axis=1) \
                    >= reach
            if nearest is None:
                nearest = int(np.argmin(extra)), cand
            if (ok & clear).any():
                k = int(np.argmin(np.where(clear, extra, math.inf)))
                out[i] = (float(cand[k, 0]), float(cand[k, 1]))
                break
        else:
            if nearest is None:
                return scn.robots[i].name
            k, cand = nearest
            out[i] = (float(cand[k, 0]), float(cand[k, 1]))
    return out


def bay_places(scn: Scenario, model: SafeModel, paths: Sequence[np.ndarray], first: Sequence[int], reach: float,
               limit: int) -> list:
    """Up to ``limit`` tries of robots waiting in bays first: ``(movers, places)`` pairs, ``places`` {index: (x, y)
    [m]}, for one robot alone, then two together.

    A robot's bay places are :func:`.bays.bay_points` beside its solo path ``paths[i]`` ((K, 2) [m], scenario
    order), the nearest along its path first; a place is kept when it lies at least ``reach`` [m] from every
    robot's goal and every other robot's start, and 2 radii + clearance (``reach`` - ``REACH_EXTRA``) from the
    other mover's place (two robots may wait side by side in one bay). The robots ``first``
    (those the failure named) are tried before the others, each alone, then together, then the others' singles
    and pairs in scenario order."""
    from mrnav_planner.fleet.bays import bay_points

    distance = reach - REACH_EXTRA
    starts = np.array([r.start for r in scn.robots], dtype=float)
    goals = np.array([r.goal for r in scn.robots], dtype=float)
    near: dict = {}  # each robot's bay places, nearest along its path first
    for i, xy in enumerate(paths):
        xy = np.asarray(xy, dtype=float)
        pts = bay_points(model, xy, distance)
        if not pts:
            continue
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        along = [s[int(np.argmin(np.hypot(*(xy - p).T)))] for p in pts]
        near[i] = [np.asarray(pts[k], dtype=float) for k in np.argsort(along, kind="stable")]

    def place_of(i: int, fixed: np.ndarray, movers: np.ndarray):
        for p in near.get(i, ()):
            if np.hypot(*(fixed - p).T).min() >= reach and \
                    (not len(movers) or np.hypot(*(movers - p).T).min() >= distance - 1e-9):
                return float(p[0]), float(p[1])
        return None

    named = [i for i in dict.fromkeys(first) if i in near]
    rest = [i for i in range(len(scn.robots)) if i in near and i not in named]
    order = [(i,) for i in named] + ([tuple(named[:2])] if len(named) >= 2 else []) + [(i,) for i in rest] + \
        [(i, j) for k, i in enumerate(named + rest) for j in (named + rest)[k + 1:] if (i, j) != tuple(named[:2])]
    out = []
    for movers in order:
        places: dict = {}
        for i in movers:
            others = [starts[j] for j in range(len(starts)) if j not in movers]
            got = place_of(i, np.array(list(goals) + others), np.array(list(places.values())).reshape(-1, 2))
            if got is None:
                break
            places[i] = got
        else:
            out.append((list(movers), places))
            if len(out) >= limit:
                break
    return out


def first_phase(scn: Scenario, places: dict) -> Scenario:
    """The first phase: each robot of ``places`` from its start to its place (no goal yaw), the others staying
    at their starts (goal = start)."""
    robots = []
    for i, r in enumerate(scn.robots):
        goal = places.get(i, r.start)
        robots.append(dataclasses.replace(r, goal=tuple(goal), goal_yaw=None))
    return dataclasses.replace(scn, name=f"{scn.name} (step aside)", robots=tuple(robots))


def second_phase(scn: Scenario, places: dict, yaws: Sequence[float]) -> Scenario:
    """The second phase: each robot of ``places`` from its place, facing ``yaws[i]`` [rad] (where the first phase
    left it), to its goal; the others from their starts, as in ``scn``."""
    robots = []
    for i, r in enumerate(scn.robots):
        if i in places:
            r = dataclasses.replace(r, start=tuple(places[i]), start_yaw=float(yaws[i]))
        robots.append(r)
    return dataclasses.replace(scn, robots=tuple(robots))


def full_motion(t0: int, xy: np.ndarray, yaw: np.ndarray) -> tuple:
    """(xy (t0 + K, 2), yaw (t0 + K,)) of a reference that starts ``t0`` samples late (``xy`` (K, 2) [m], ``yaw``
    (K,) [rad]): the robot stands at its first sample before."""
    xy, yaw = np.asarray(xy, dtype=float), np.asarray(yaw, dtype=float)
    return (np.vstack([np.repeat(xy[:1], t0, axis=0), xy]),
            np.concatenate([np.repeat(yaw[:1], t0), yaw]))


def join(first: tuple, second: tuple, at: int, tol: float = 1e-6) -> Optional[tuple]:
    """One robot's motion (xy (K, 2) [m], yaw (K,) [rad]) from t = 0: ``first`` (xy, yaw) from t = 0, held at its
    last sample up to sample ``at``, then ``second`` (xy, yaw) from sample ``at`` on (its sample 0 there).
    None when the second does not start where the first ends (within ``tol`` [m]) or the first is still moving
    after sample ``at``."""
    xy1, yaw1 = first
    xy2, yaw2 = second
    if len(xy1) > at + 1 or math.dist(xy1[-1], xy2[0]) > tol:
        return None
    hold = at + 1 - len(xy1)
    xy = np.vstack([xy1, np.repeat(xy1[-1:], hold, axis=0), xy2[1:]])
    yaw = np.concatenate([yaw1, np.repeat(yaw1[-1:], hold), yaw2[1:]])
    return xy, yaw


def _rest_around(xy: np.ndarray, yaw: np.ndarray, at: int) -> tuple:
    """(first, last) samples of the rest of the motion ``xy`` (K, 2), ``yaw`` (K,) that holds sample ``at`` (at one
    pose from ``first`` to ``last``); ``last`` is K - 1 when the robot stays there to its end, and first = last =
    ``at`` when it moves there."""
    at = min(int(at), len(xy) - 1)
    same = np.all(xy[1:] == xy[:-1], axis=1) & (yaw[1:] == yaw[:-1])  # sample k + 1 at sample k's pose
    first = last = at
    while first > 0 and same[first - 1]:
        first -= 1
    while last < len(same) and same[last]:
        last += 1
    return first, last


def _cut(motion: tuple, last: int, cut: int) -> tuple:
    """``motion`` (xy, yaw) with the ``cut`` samples of rest that end at sample ``last`` taken out: what follows comes
    ``cut`` samples sooner."""
    keep = np.r_[0:last - cut + 1, last + 1:len(motion[0])]
    return motion[0][keep], motion[1][keep]


def leave_sooner(motions: Sequence[tuple], at: int, distance: float, step: int, sweeps: int = 2) -> tuple:
    """The joined ``motions`` (each (xy (K, 2) [m], yaw (K,) [rad]) from t = 0) with the robots leaving the rest they
    hold at sample ``at`` (the phases' join) as much sooner as the others' motions allow, and the sample each
    robot leaves it at (None: it is not at rest there, or stays there to its end).

    The robots wait for the first phase's last arrival, though most need not: robots that stayed at their starts
    while another drove into a bay may go as soon as their way is clear. First all together: every robot whose
    rest there is long enough has it cut by as many samples (the second phase's timing among them kept), the
    largest multiple of ``step`` samples that keeps every pair ``distance`` [m] apart at every instant (exact,
    :func:`.separation.first_conflict`). Then each robot alone, the latest first, ``sweeps`` times over (a robot
    that left sooner frees the way for another), by the largest multiple of ``step`` that keeps it apart from the
    others. The motion after a rest is the same, only sooner, so its speeds and accelerations are those checked
    already."""
    from mrnav_planner.fleet.separation import first_conflict

    out = [(np.asarray(xy, dtype=float), np.asarray(yaw, dtype=float)) for xy, yaw in motions]
    runs = [_rest_around(xy, yaw, at) for xy, yaw in out]  # each robot's rest: (first, last) samples
    runs = [r if r[0] < r[1] < len(m[0]) - 1 else None for m, r in zip(out, runs)]  # None: moving, or there to the end
    longest = max((r[1] - r[0] for r in runs if r is not None), default=0)
    for cut in range(longest // step * step, 0, -step):
        fits = [r is not None and r[1] - r[0] >= cut for r in runs]
        cand = [_cut(m, r[1], cut) if f else m for m, r, f in zip(out, runs, fits)]
        if all(first_conflict(m[0], [o[0] for o in cand[q + 1:]], distance) is None for q, m in enumerate(cand[:-1])):
            out = cand
            runs = [(r[0], r[1] - cut) if f else r for r, f in zip(runs, fits)]
            break
    for _ in range(max(int(sweeps), 1)):
        changed = False
        for i in sorted(range(len(out)), key=lambda q: -len(out[q][0])):
            if runs[i] is None or runs[i][1] - runs[i][0] < step:
                continue
            first, last = runs[i]
            others = [m[0] for q, m in enumerate(out) if q != i]
            for cut in range((last - first) // step * step, 0, -step):
                got = _cut(out[i], last, cut)
                if first_conflict(got[0], others, distance) is None:
                    out[i], runs[i], changed = got, (first, last - cut), True
                    break
        if not changed:
            break
    leave = [None if r is None else r[1] for r in runs]
    return out, leave


def shorter_waits(motions: Sequence[tuple], distance: float, step: int, sweeps: int = 2) -> list:
    """``motions`` (each (xy (K, 2) [m], yaw (K,) [rad]) from t = 0) with every wait shortened as much as the others'
    motions allow: each rest of a robot before its last motion (a start delay too, not its parking at the goal),
    the earliest first, cut by the largest multiple of ``step`` samples that keeps it ``distance`` [m] from every
    other robot at every instant (exact, :func:`.separation.first_conflict`); the latest robot first, ``sweeps``
    times over. A joined plan's second phase was timed for robots that all set off at the join: once some left
    sooner (:func:`leave_sooner`), a robot waiting for them to pass (in a bay) waits longer than it needs."""
    from mrnav_planner.fleet.separation import first_conflict

    out = [(np.asarray(xy, dtype=float), np.asarray(yaw, dtype=float)) for xy, yaw in motions]
    for _ in range(max(int(sweeps), 1)):
        changed = False
        for i in sorted(range(len(out)), key=lambda q: -len(out[q][0])):
            others = [m[0] for q, m in enumerate(out) if q != i]
            k = 0
            while True:
                xy, yaw = out[i]
                run = _next_rest(xy, yaw, k, step)
                if run is None:
                    break
                first, last = run
                for cut in range((last - first) // step * step, 0, -step):
                    got = _cut(out[i], last, cut)
                    if first_conflict(got[0], others, distance) is None:
                        out[i], changed, last = got, True, last - cut
                        break
                k = last + 1
        if not changed:
            break
    return out


def _next_rest(xy: np.ndarray, yaw: np.ndarray, k: int, step: int) -> Optional[tuple]:
    """(first, last) samples of the first rest of at least ``step`` samples from sample ``k`` on that the motion
    ``xy`` (K, 2), ``yaw`` (K,) leaves again (its parking at the end is none); None when there is none."""
    same = np.all(xy[1:] == xy[:-1], axis=1) & (yaw[1:] == yaw[:-1])  # sample j + 1 at sample j's pose
    moving = np.flatnonzero(~same)
    if not len(moving):
        return None
    end = int(moving[-1])  # its last motion leaves sample end
    j = k
    while j < end:
        if same[j]:
            first = j
            while j < end and same[j]:
                j += 1
            if j - first >= step:
                return first, j
        j += 1
    return None
