"""Fleets planned one robot at a time: the moves of :mod:`.fleet.pebbles`, each planned alone, then scheduled.

The last resort of :func:`mrnav_planner.planner.plan`, for a fleet that neither one phase nor two place (a
T-junction of corridors one robot wide, where the stem must be emptied before it is used to wait in): the
roadmap search gives the order of moves, one robot driving at a time while the others stand still; each
move is planned for its robot alone among the standing robots' discs, or along the roadmap's own path where
that arrives sooner (the fleet plan of the move where neither can be had), and then each move starts as early
as the moves before it allow (:func:`.fleet.move_schedule.schedule`, exactly checked), so robots whose ways do
not cross drive at the same time.

No ROS. Lengths in metres, times in seconds (samples of T inside), angles in radians.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.geometry import Circle
from mrnav_sim.model.scenario import Scenario, task_speed

from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError, PlanningTimeout
from mrnav_planner.fleet import move_schedule, pebbles
from mrnav_planner.fleet import step_aside
from mrnav_planner.fleet.bays import bay_points
from mrnav_planner.fleet.separation import first_conflict
from mrnav_planner.joined_motions import TIMING_NOTES, first_move, joined_timing_notes
from mrnav_planner.path.clearance import SafeModel, exact_clearance, polyline_length
from mrnav_planner.path.timing import wheel_figures
from mrnav_planner.result import Plan, Reference, RobotPlan



def _stage(scn: Scenario, poses: list, mover: int, goal: tuple, goal_yaw: Optional[float], k: int) -> Scenario:
    """The scenario of move ``k`` (from 0): every robot from its pose ``poses[i]`` ((x, y) [m], yaw [rad] or None),
    the ``mover`` to ``goal`` (facing ``goal_yaw``, or free), the others staying where they are."""
    robots = []
    for i, r in enumerate(scn.robots):
        xy, yaw = poses[i]
        if i == mover:
            robots.append(dataclasses.replace(r, start=tuple(xy), start_yaw=yaw, goal=tuple(goal), goal_yaw=goal_yaw))
        else:
            robots.append(dataclasses.replace(r, start=tuple(xy), start_yaw=yaw, goal=tuple(xy), goal_yaw=None))
    return dataclasses.replace(scn, name=f"{scn.name} (move {k + 1})", robots=tuple(robots))


def _discs(stage: Scenario, i: int) -> tuple:
    """The robots standing still in move ``stage`` (all but the mover ``i``) as discs of the robot's radius: a path
    kept ``radius + clearance`` from them keeps 2 radii + clearance from their centres."""
    return tuple(Circle(center=tuple(r.start), radius=stage.robot.radius) for j, r in enumerate(stage.robots) if j != i)


def _alone(stage: Scenario, cfg: PlannerConfig, i: int, seed: int):
    """Robot ``i``'s plan (:class:`~mrnav_planner.planner.RobotPlan`) of the move of ``stage``, planned as one robot
    among the others' discs (:func:`_discs`: they stand still all through the move, so that is exact, and it spares
    the fleet coordination's waits and detours round robots that never move). Raises
    :class:`~mrnav_planner.errors.PlanningError` where it finds no path."""
    from mrnav_planner.planner import plan

    alone = dataclasses.replace(stage, robots=(stage.robots[i],), obstacles=tuple(stage.obstacles) + _discs(stage, i))
    return plan(alone, seed, cfg).robots[0]


def _roadmap_plan(stage: Scenario, i: int, path: np.ndarray, xy: np.ndarray, yaw: np.ndarray, kind: str, peak: float,
                  notes: list, t0: float):
    """Robot ``i``'s plan (:class:`~mrnav_planner.planner.RobotPlan`) of the move of ``stage`` along the roadmap's
    ``path`` with the reference ``xy`` (K, 2) [m], ``yaw`` (K,) [rad] from t = 0 (``kind`` of curve, ``peak`` wheel
    speed [m/s]), begun at ``t0`` (:func:`time.perf_counter`)."""
    ref = Reference(t=np.arange(len(xy)) * stage.sample_time, x=xy[:, 0].copy(), y=xy[:, 1].copy(), yaw=yaw.copy())
    return RobotPlan(name=stage.robots[i].name, qo_waypoints=path, waypoints=path, reference=ref,
                     length_m=polyline_length(xy), planning_time_s=time.perf_counter() - t0, iterations=0,
                     cost_history=(), start_delay_s=0.0, curve=kind,
                     clearance_m=exact_clearance(xy, stage.workspace.bounds, stage.obstacles), peak_wheel_speed=peak,
                     notes=tuple(notes))


ROADMAP_NOTE = "a move along the roadmap's path"


def _along_roadmap(stage: Scenario, cfg: PlannerConfig, i: int, path: np.ndarray):
    """Robot ``i``'s plan of the move of ``stage`` along the roadmap's ``path`` ((K, 2) [m], its nodes from where it
    stands to its stop; see :func:`_roadmap_plan`): the reference through it (:func:`.path.solo.timed_reference`,
    smooth where that keeps clear, else the polyline, which keeps 2 radii + clearance from the robots standing still
    as the roadmap's edges do) kept ``radius + clearance`` from the obstacles and from each standing robot's disc.
    Raises ``ValueError`` when no candidate does."""
    from mrnav_planner.path import solo

    t0 = time.perf_counter()
    notes = [ROADMAP_NOTE]
    path = np.asarray(path, dtype=float)
    timed, kind, _clear = solo.timed_reference(stage, cfg, path, tuple(stage.obstacles) + _discs(stage, i), notes,
                                               stage.robots[i])
    return _roadmap_plan(stage, i, path, timed.xy, timed.yaw, kind, timed.peak_wheel_speed, notes, t0)


def _corners(path: np.ndarray, bounds, obstacles, keep: float) -> np.ndarray:
    """The nodes of ``path`` (K, 2) [m] kept where straight segments between them stay ``keep`` [m] from every
    obstacle and wall (exactly): from each kept node, the farthest later node it sees so (the next at least)."""
    out, k = [0], 0
    while k < len(path) - 1:
        j = len(path) - 1
        while j > k + 1 and exact_clearance(path[[k, j]], bounds, obstacles) < keep - 1e-9:
            j -= 1
        out.append(j)
        k = j
    return path[out]


def _stopping_at_corners(stage: Scenario, cfg: PlannerConfig, i: int, path: np.ndarray):
    """Robot ``i``'s plan of the move of ``stage`` along the roadmap's ``path`` (see :func:`_along_roadmap`) driven
    straight from corner to corner (:func:`_corners`, round the obstacles and the standing robots' discs), stopping
    at each and turning in place to the next leg: where the smoothed path would turn faster than a turn in place,
    through a gap 1 cm wider than two robots. Raises ``ValueError`` where a leg cannot be timed."""
    from mrnav_planner.path import solo, smoothing, timing, turns

    t0 = time.perf_counter()
    task, dt = stage.robots[i], stage.sample_time
    obstacles = tuple(stage.obstacles) + _discs(stage, i)
    path = _corners(np.asarray(path, dtype=float), stage.workspace.bounds, obstacles, stage.safety_radius)
    speed = task_speed(stage, task)
    ramp, limits = solo.ramp_time(cfg, speed), solo.turn_limits(stage, cfg)
    xy, yaw = [path[:1]], [np.array([math.nan if task.start_yaw is None else float(task.start_yaw)])]
    peak = 0.0
    for k in range(len(path) - 1):
        try:
            leg = timing.time_curve(smoothing.polyline_curve(path[k:k + 2]), dt, speed, stage.robot, ramp,
                                    max_wheel_step=cfg.max_wheel_acceleration * dt)
        except timing.TimingError as exc:
            raise ValueError(f"leg {k + 1} of the roadmap's path: {exc}") from None
        before = None if not math.isfinite(yaw[-1][-1]) else float(yaw[-1][-1])
        leg, _ = turns.add_turns(leg, dt, limits, before, task.goal_yaw if k == len(path) - 2 else None, 0.0)
        xy.append(leg.xy[1:])
        yaw.append(np.asarray(leg.yaw, dtype=float)[1:])
        if not math.isfinite(yaw[0][0]):
            yaw[0][0] = float(leg.yaw[0])  # (no start yaw given: it faces along its first leg)
        peak = max(peak, leg.peak_wheel_speed)
    notes = [ROADMAP_NOTE + ", straight from corner to corner, turning in place at each"]
    return _roadmap_plan(stage, i, path, np.vstack(xy), np.concatenate(yaw), "polyline", peak, notes, t0)


def _turns_within(robot_plan, cfg: PlannerConfig, dt: float) -> bool:
    """Whether the reference of ``robot_plan`` turns no faster than ``cfg.turn_rate`` [rad/s] in any sample of
    ``dt`` [s] (as a turn in place may: the roadmap's polyline, smoothed into a tight corner, can turn faster)."""
    yaw = np.unwrap(robot_plan.reference.yaw)
    return len(yaw) < 2 or float(np.abs(np.diff(yaw)).max()) <= cfg.turn_rate * dt * (1.0 + 1e-6) + 1e-9


def _move(stage: Scenario, cfg: PlannerConfig, i: int, seed: int, path: np.ndarray) -> tuple:
    """(robot ``i``'s plan of the move of ``stage``, None), or (None, why none): the earlier arrival of the one
    planned alone among the standing robots (:func:`_alone`) and the one along the roadmap's ``path`` ((K, 2) [m],
    :func:`_along_roadmap`: through a gap 1 cm wider than two robots, which the planner's margin and polygons miss,
    it is the shorter) where that turns no faster than a turn in place; else the stage's fleet plan; else the one
    along the roadmap however fast it turns."""
    from mrnav_planner.planner import plan

    found, whys, roadmap = [], [], None
    try:
        found.append(_alone(stage, cfg, i, seed))
    except PlanningError as exc:
        whys.append(f"alone among the robots standing still: {exc}")
    try:
        roadmap = _along_roadmap(stage, cfg, i, path)
    except ValueError as exc:
        whys.append(f"along the roadmap's path: {exc}")
    else:
        if _turns_within(roadmap, cfg, stage.sample_time):
            found.append(roadmap)
        else:  # (a tight corner: straight legs and turns in place instead)
            try:
                found.append(_stopping_at_corners(stage, cfg, i, path))
            except ValueError as exc:
                whys.append(f"along the roadmap's path from corner to corner: {exc}")
    if found:
        return min(found, key=lambda p: p.reference.t[-1] - p.reference.t[0]), None
    try:
        return plan(stage, seed, cfg).robots[i], None
    except PlanningError as exc:
        if roadmap is not None:
            return roadmap, None
        return None, "; ".join([str(exc)] + whys)


QUICK = 4  # a quick search expands this fraction (1 / QUICK) of the configurations a full one does


def _search(scn: Scenario, model: SafeModel, paths: list, distance: float, reach: float,
            deadline: float) -> "list | str":
    """[(a roadmap, the moves found on it (:func:`.pebbles.solve`)), ...], one or two, or why none was found (with
    the roadmap's size).

    Lanes beside the paths (:func:`.pebbles.lane_offsets`) let robots pass abreast, and some fleets need them, but
    they enlarge the search, and it can then lose its way where the roadmap without them is solved at once (eight
    robots reversing their order through a junction of 1 m arms: 15 moves in 0.1 s without the lanes, 28 in 92 s
    with them, 60 000 configurations allowed). Every order found in the fuzz trial's scenes was found within a few
    hundred configurations, so each roadmap is first searched quickly (1 / ``QUICK`` of the configurations), the
    one with lanes first; where neither finds an order, the one with lanes to the end of the search's limits
    (``deadline``, a :func:`time.perf_counter` value). A roadmap whose lanes are nowhere free is searched once."""
    starts, goals = [r.start for r in scn.robots], [r.goal for r in scn.robots]
    bays = [p for xy in paths for p in bay_points(model, np.asarray(xy, dtype=float), distance)]
    lanes = pebbles.roadmap(model, starts, goals, paths, bays, pebbles.lane_offsets(distance, reach))
    plain = pebbles.roadmap(model, starts, goals, paths, bays)
    quick = max(pebbles.expansion_limit(len(scn.robots)) // QUICK, 1)
    usable = [rm for rm in (lanes, plain) if len(rm.nodes) <= pebbles.MAX_NODES]
    if not usable:
        return f"not tried: the roadmap of the free space has {len(plain.nodes)} places, more than {pebbles.MAX_NODES}"
    tries = [(lanes, quick), (plain, quick), (lanes, None)]
    if len(usable) < 2 or len(plain.nodes) == len(lanes.nodes):  # (one roadmap to search, or the same one twice)
        tries = [(usable[0], None)]
    why, found = "", []
    for rm, limit in tries:
        if found and limit is None:  # (a quick search found one: no full one)
            break
        got = pebbles.solve(rm, distance, reach, limit=limit, deadline=deadline)
        if not isinstance(got, str):
            found.append((rm, got))
            continue
        why = f"{got} ({len(rm.nodes)} places)"
        if (rm is lanes and got == pebbles.NONE_EXISTS) or time.perf_counter() > deadline:
            break
    return found or why


def plan_moves(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seed: int,
               progress: Optional[Callable[[str], None]], paths: list, search_time: float = pebbles.SEARCH_TIME,
               why: str = "no attempt placed the fleet in one phase or two") -> tuple:
    """(the plan, None) of the fleet ``scn`` planned one robot at a time, ``paths`` each robot's solo path ((K, 2)
    [m], scenario order) for the roadmap; (None, why) when the roadmap search finds no order of moves within
    ``search_time`` [s] (and ``coordination_time_limit``) or a move cannot be planned. The plan's references start
    at t = 0 as a plan of one phase's do; its note says ``why`` it was planned so. Where both roadmaps give an order
    of moves (:func:`_search`), both are planned and the better plan is kept (the smaller makespan, then sum of
    arrivals): the shorter order is not always the better plan (a 4 x 4 grid mirrored in place: moves of 68.3 m
    with the lanes, of 77.0 m without, and makespans of 99.2 s and 77.2 s)."""

    t0 = time.perf_counter()
    n = len(scn.robots)
    if n > pebbles.MAX_ROBOTS:
        return None, f"not tried for more than {pebbles.MAX_ROBOTS} robots"
    distance = 2.0 * scn.robot.radius + scn.clearance
    budget = search_time if cfg.coordination_time_limit <= 0 else min(search_time, cfg.coordination_time_limit)
    found = _search(scn, model, paths, distance, distance + step_aside.REACH_EXTRA, t0 + budget)
    if isinstance(found, str):
        return None, found
    best, failed = None, ""
    for k, (rm, got) in enumerate(found):
        if progress is not None and len(found) > 1:
            progress(f"one robot at a time: the order of moves on roadmap {k + 1} of {len(found)} "
                     f"({'with' if k == 0 else 'without'} lanes beside the paths), the better plan kept")
        got_plan, failed = _drive(scn, cfg, seed, progress, rm, got, why, t0)
        if got_plan is not None and (best is None or _figures(got_plan) < tuple(f - 1e-6 for f in _figures(best))):
            best = got_plan
    return (best, None) if best is not None else (None, failed)


def _figures(p: Plan) -> tuple:
    """(makespan, sum of arrivals) [s] of the plan ``p`` (its references' last stamps)."""
    ends = [float(r.reference.t[-1]) for r in p.robots]
    return max(ends), sum(ends)


def _drive(scn: Scenario, cfg: PlannerConfig, seed: int, progress: Optional[Callable[[str], None]],
           rm: "pebbles.Roadmap", got: list, why: str, t0: float) -> tuple:
    """(the plan, None) of the fleet ``scn`` driven by the moves ``got`` found on the roadmap ``rm`` (each move
    planned with the others standing still, then scheduled as early as the moves before it allow); (None, why) when
    a move cannot be planned. ``t0`` is when the planning began (:func:`time.perf_counter`), for
    ``coordination_time_limit``; ``why`` goes into the plan's note."""
    n = len(scn.robots)
    distance = 2.0 * scn.robot.radius + scn.clearance
    reach = distance + step_aside.REACH_EXTRA
    moves = pebbles.simplify(rm, got, distance, reach)
    if progress is not None:
        progress(f"no attempt places the fleet in one phase or two: planning it one robot at a time, {len(moves)} moves "
                 f"found on a roadmap of {len(rm.nodes)} places")
    dt = scn.sample_time
    inner = dataclasses.replace(cfg, step_aside=False, turn_threshold=min(cfg.turn_threshold, step_aside.TURN_THRESHOLD))
    poses = [(tuple(r.start), r.start_yaw) for r in scn.robots]
    driven = []  # the moves' motions: (robot, xy (L + 1, 2) [m], yaw (L + 1,) [rad]), in the roadmap's order
    sequential = [0] * n  # [samples] each robot's arrival with the moves run one after the other
    last_move = {m.robot: k for k, m in enumerate(moves)}
    parts: list = [[] for _ in scn.robots]  # each robot's own plans (RobotPlan) of its moves
    stops: list = [[] for _ in scn.robots]  # each robot's stops before its goal (x, y) [m]
    for k, m in enumerate(moves):
        if cfg.coordination_time_limit > 0 and time.perf_counter() - t0 > cfg.coordination_time_limit:
            raise PlanningTimeout(scn.robots[m.robot].name, f"coordinating the fleet one robot at a time took longer "
                                  f"than coordination_time_limit = {cfg.coordination_time_limit:g} s")
        i = m.robot
        final = last_move[i] == k
        r = scn.robots[i]
        goal = tuple(r.goal) if final else tuple(float(c) for c in rm.nodes[m.path[-1]])
        if progress is not None:
            progress(f"one robot at a time: move {k + 1}/{len(moves)}, {r.name} to ({goal[0]:.2f}, {goal[1]:.2f})")
        stage = _stage(scn, poses, i, goal, r.goal_yaw if final else None, k)
        own, failed = _move(stage, inner, i, seed, rm.nodes[list(m.path)])
        if own is None:
            return None, f"move {k + 1} of {len(moves)} ({r.name} to ({goal[0]:.2f}, {goal[1]:.2f}) m): {failed}"
        xy, yaw = step_aside.full_motion(int(round(own.reference.t[0] / dt)), own.reference.xy, own.reference.yaw)
        if math.dist(xy[0], poses[i][0]) > 1e-6:  # pragma: no cover - a plan starts at its robot's start
            return None, f"move {k + 1} of {len(moves)} does not start where {r.name} stands"
        driven.append((i, xy, yaw))
        sequential[i] = sum(len(d[1]) - 1 for d in driven)
        poses[i] = (goal, float(yaw[-1]))
        parts[i].append(own)
        if not final:
            stops[i].append(goal)
    # each move as early as the moves before it allow (one after the other, they keep clear: so do these)
    scheduled = move_schedule.schedule([(r.start, math.nan if r.start_yaw is None else r.start_yaw)
                                        for r in scn.robots], driven, distance)
    if scheduled is None:  # pragma: no cover - the moves one after the other keep clear
        return None, "the moves, each planned with the others standing still, come closer than 2 radii + clearance"
    motions = []
    for j, (xy, yaw) in enumerate(scheduled):
        known = np.flatnonzero(np.isfinite(yaw))
        first = float(yaw[known[0]]) if len(known) else float(scn.robots[j].goal_yaw or 0.0)
        yaw[:known[0] if len(known) else len(yaw)] = first  # (no start yaw given: it faces along its first move)
        moving = np.flatnonzero(np.any(xy[1:] != xy[:-1], axis=1) | (yaw[1:] != yaw[:-1]))
        end = int(moving[-1]) + 2 if len(moving) else 1
        motions.append((xy[:end], yaw[:end]))  # (parked at its last sample after its end)
    if any(first_conflict(mo[0], [o[0] for o in motions[q + 1:]], distance) is not None
           for q, mo in enumerate(motions[:-1])):  # pragma: no cover - each move is checked against the others
        return None, "the scheduled moves come closer than 2 radii + clearance"
    robots = []
    for j, (xy, yaw) in enumerate(motions):
        own = parts[j]
        k0 = first_move(xy, yaw)
        xy, yaw = xy[k0:], yaw[k0:]
        if len(xy) < 2:
            xy, yaw = np.vstack([xy, xy]), np.concatenate([yaw, yaw])
        k = np.arange(len(xy))
        peak, step = wheel_figures(xy, yaw, dt, scn.robot)
        notes_j = []
        if stops[j]:
            notes_j.append("moves in turn with the others, one robot at a time: stops at " +
                           ", ".join(f"({x:.2f}, {y:.2f})" for x, y in stops[j]) + " m on its way, then drives to its goal")
        notes_j += [note for p in own for note in p.notes if not note.startswith(TIMING_NOTES)]
        notes_j += joined_timing_notes(xy, yaw, k0, dt)
        last = own[-1] if own else None
        start = np.asarray(scn.robots[j].start, dtype=float)[None]
        robots.append(RobotPlan(
            name=scn.robots[j].name,
            qo_waypoints=np.vstack([own[0].qo_waypoints] + [p.qo_waypoints[1:] for p in own[1:]]) if own else start,
            waypoints=np.vstack([own[0].waypoints] + [p.waypoints[1:] for p in own[1:]]) if own else start,
            reference=Reference(t=(k0 + k) * dt, x=xy[:, 0].copy(), y=xy[:, 1].copy(), yaw=yaw.copy()),
            length_m=polyline_length(xy), planning_time_s=sum(p.planning_time_s for p in own),
            iterations=sum(p.iterations for p in own), cost_history=last.cost_history if last else (),
            start_delay_s=k0 * dt, curve=last.curve if last else "polyline",
            clearance_m=min((p.clearance_m for p in own), default=math.inf), peak_wheel_speed=peak,
            notes=tuple(dict.fromkeys(notes_j)), peak_wheel_step=step))
    ends = [len(mo[0]) - 1 for mo in motions]
    notes = [f"placed one robot at a time ({why}): {len(moves)} moves found "
             f"on a roadmap of {len(rm.nodes)} places of the free space, each planned with the others standing still, "
             f"then each move started as early as the moves before it allow: makespan {max(sequential) * dt:.1f} -> "
             f"{max(ends) * dt:.1f} s, sum of arrivals {sum(sequential) * dt:.1f} -> {sum(ends) * dt:.1f} s (the "
             f"moves one after the other -> the plan)"]
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes)), None
