"""What the fleet coordinator (:mod:`.coordination`) is given by the planner: each robot's first choice as an
:class:`~.coordination.Option` (:func:`as_option`), the path alternatives it may ask for (:func:`detour_builder`:
via a point, along a chain of via points, around robots parked at their goals), its settings
(:func:`coordination_settings`), the smooth tuning curves (:func:`smoother`), and the coordinator that gives
velocity-tuned motions back the turns in place of their robot (:class:`TurningCoordinator`).

Used for a whole fleet (:mod:`.space_time`) and for a robot re-planned at run time
(:mod:`mrnav_planner.live.replan`). No ROS; lengths in metres, times in seconds.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.geometry import Circle
from mrnav_sim.model.scenario import Scenario

from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import coordination
from mrnav_planner.path import quarter_orbits
from mrnav_planner.path import smoothing
from mrnav_planner.path import timing
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.path.solo import timed_reference, with_turns
from mrnav_planner.path.tighten import tighten

# an alternative whose own reference changes a wheel speed from one sample to the next by more than this many times
# the limit (``max_wheel_acceleration`` x T) is not built: a detour via a point whose leg turns back on the spot
# (146 degrees: 0.16 m/s, three times the limit, before its tuning drove it at 0.34 m/s); 2 % for the sampling
WHEEL_STEP_MARGIN = 1.02


def as_option(timed: timing.Timed, waypoints: np.ndarray, kind: str, clear: float, label: str) -> coordination.Option:
    """The coordinator's option of a timed reference ``timed`` through ``waypoints`` (M, 2) [m]: its polyline, solo
    timing, speed and speed cap, with the curve ``kind``, exact clearance ``clear`` [m] and ``label``."""
    curve = smoothing.polyline_curve(timed.xy)  # the exactly checked reference polyline itself
    cap = None
    if timed.speed_cap is not None:  # the cap along the curve's arc length, at the samples' chord lengths
        grid, speeds = timed.speed_cap
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(timed.xy, axis=0).T))])
        first = np.flatnonzero(np.concatenate([[True], np.diff(chord) > 0.0]))
        cap = (chord[first], np.interp(timed.s[first], grid, speeds))
    return coordination.Option(waypoints=waypoints, curve=curve, solo_xy=timed.xy, solo_yaw=timed.yaw, kind=kind,
                               clearance=clear, speed=max(timed.speed, 1e-6), label=label, speed_cap=cap)


def leg(cfg: PlannerConfig, model: SafeModel, a: np.ndarray, b: np.ndarray, search: bool = True,
        from_end: bool = False, straight: Optional[bool] = None) -> Optional[np.ndarray]:
    """Straight segment a-b when free, else (with ``search``) a tightened quarter-orbit path; None if none.

    The quarter orbits are centred on ``b`` (the leg's goal), or with ``from_end`` on ``a`` (the path is
    searched from ``b`` and reversed): legs that share an end then share one cached cell graph
    (:func:`quarter_orbits.goal_tree`), e.g. every detour leg from a robot's start or to its goal.
    ``straight``: the caller's answer of ``model.segments_free`` for a-b, if it has one (not tested again)."""
    if straight is None:
        straight = bool(model.segments_free(a[None], b[None])[0])
    if straight:
        return np.array([a, b])
    if not search:
        return None
    src, dst = (b, a) if from_end else (a, b)
    try:  # searched from a: the same segment found blocked above (from b: the reversed one, tested there)
        qo = quarter_orbits.search(model, src, dst, cfg.qo_radius_step, cfg.qo_refinements, cfg.qo_max_cells,
                                   straight_blocked=not from_end)
    except quarter_orbits.NoPathError:
        return None
    path = tighten(model, quarter_orbits.simplify(model, qo.path))
    return path[::-1].copy() if from_end else path


def detour_builder(scn: Scenario, cfg: PlannerConfig, model: SafeModel):
    """The coordinator's path alternatives: via a point, or around discs (robots parked at their goals).

    ``build(i, via, discs, search=True, checked=False)``: robot ``i``'s path via the point ``via`` (2,), along the
    chain of via points ``via`` (M, 2) (straight legs, each tested free, unless ``checked``: the caller tested
    what it needs, e.g. a lane that keeps to the robot's own path where the walls are close, and only the exact
    clearance check of the reference decides), or round the ``discs`` (D, 2) with ``via`` None; with ``search``
    legs that are not straight are searched. An alternative whose own reference steps a wheel speed beyond
    ``WHEEL_STEP_MARGIN`` x ``max_wheel_acceleration`` x T is not built. Returns (option or None, whether a search
    was made)."""
    r = scn.robot.radius
    need = 2.0 * r + scn.clearance
    built: dict = {}  # the same request (robot, via, discs, search) builds the same path: built once
    step_limit = WHEEL_STEP_MARGIN * cfg.max_wheel_acceleration * scn.sample_time  # [m/s] per sample; 0: none
    stats: collections.Counter = collections.Counter()  # requests by outcome (for benchmarks and profiles)

    def build(i: int, via, discs: np.ndarray, search: bool = True, checked: bool = False):
        key = (i, None if via is None else np.asarray(via, dtype=float).tobytes(),
               np.asarray(discs, dtype=float).tobytes(), bool(search)) + ((True,) if checked else ())
        stats["requests"] += 1
        if key not in built:
            built[key] = _build(i, via, discs, search, checked)
        else:
            stats["asked again"] += 1
        alt, searched = built[key]
        # a copy: callers relabel the options they keep
        return (None if alt is None else dataclasses.replace(alt)), searched

    def _build(i: int, via, discs: np.ndarray, search: bool = True, checked: bool = False):
        task = scn.robots[i]
        start = np.asarray(task.start, dtype=float)
        goal = np.asarray(task.goal, dtype=float)
        m, obstacles = model, list(scn.obstacles)
        if len(discs):
            keep = [c for c in discs if math.dist(c, task.start) >= need and math.dist(c, task.goal) >= need]
            if not keep:
                stats["no path: every disc at its start or goal"] += 1
                return None, False
            m = model.with_discs(np.asarray(keep), r + model.inflation, cfg.polygon_sides)
            obstacles += [Circle(center=(float(c[0]), float(c[1])), radius=r) for c in keep]
        if via is not None and np.ndim(via) == 2:  # a chain of via points (a roundabout): straight legs only
            chain = np.vstack([start, np.asarray(via, dtype=float), goal])
            if not checked and not (m.points_free(chain[1:-1]).all() and m.segments_free(chain[:-1], chain[1:]).all()):
                stats["no path: chain blocked"] += 1
                return None, False
            path, straight = chain, True
            label = f"{len(chain) - 2} via points"
        elif via is not None:
            via = np.asarray(via, dtype=float)
            if not m.points_free(via[None])[0]:
                stats["no path: via point blocked"] += 1
                return None, False
            free = m.segments_free(np.array([start, via]), np.array([via, goal]))
            straight = bool(free.all())
            if not straight and not search:
                stats["no path: legs not straight (no search)"] += 1
                return None, False
            if straight:  # both legs are their straight segments (what leg would test again and return)
                first, second = np.array([start, via]), np.array([via, goal])
            else:  # (each leg's straight segment tested just above)
                first = leg(cfg, m, start, via, search, from_end=True, straight=bool(free[0]))
                second = leg(cfg, m, via, goal, search, straight=bool(free[1])) if first is not None else None
            if first is None or second is None:
                stats["no path: no leg"] += 1
                return None, not straight
            path = np.vstack([first, second[1:]])
            label = f"detour via ({via[0]:.2f}, {via[1]:.2f})"
        else:
            straight = False
            path = leg(cfg, m, start, goal)
            if path is None:
                stats["no path: none around the discs"] += 1
                return None, True
            label = "path around the robots parked at their goals"
        try:
            timed, kind, clear = timed_reference(scn, cfg, path, obstacles, [], task)
        except ValueError:
            stats["no path: no safe reference"] += 1
            return None, not straight
        if step_limit > 0 and timing.wheel_figures(timed.xy, timed.yaw, scn.sample_time, scn.robot)[1] > step_limit:
            stats["no path: a wheel steps beyond the limit (turns back on the spot)"] += 1
            return None, not straight
        stats["built" if straight else "built (searched)"] += 1
        return as_option(timed, path, kind, clear, label), not straight

    build.stats = stats
    build.model = model  # (the robots' safe model: lanes are clipped to it, see space_time._keep_right)
    # whether a timed motion ((K, 2) [m], (K,) [rad]) keeps every wheel step within the margin (a robot waiting in a
    # bay must not brake into the tight turn there harder than its wheels may: Coordinator.place's bays)
    build.wheel_steps_ok = (lambda xy, yaw: step_limit <= 0 or
                            timing.wheel_figures(xy, yaw, scn.sample_time, scn.robot)[1] <= step_limit)
    build.built = built  # (a forked search's new builds come back into it, see fleet/speculative.py)
    return build


def coordination_settings(scn: Scenario, cfg: PlannerConfig) -> coordination.Settings:
    """The coordinator's settings for a scenario and planner configuration (fleet planning and re-planning)."""
    need = 2.0 * scn.robot.radius + scn.clearance
    return coordination.Settings(distance=need, dt=scn.sample_time, max_acceleration=cfg.max_acceleration,
                                 max_wait=cfg.max_delay, detour_gain=cfg.detour_gain,
                                 detour_offsets=tuple(sorted({need, *(cfg.detour_offset * f for f in (0.5, 1.0, 2.0, 3.0, 4.5))})),
                                 max_reorders=cfg.max_reorders, time_limit=cfg.coordination_time_limit,
                                 lane_late=cfg.lane_late)


def tuned_with_turns(scn: Scenario, cfg: PlannerConfig, i: int, xy: np.ndarray, yaw: np.ndarray):
    """A velocity-tuned motion (which lost the turns in place) with them back: (xy, yaw, samples delayed).

    The start turn takes the place of the tuned motion's wait at its start where there is one, so the
    motion is delayed only by the part of the turn longer than that wait.
    """
    base = timing.Timed(s=np.zeros(len(xy)), xy=xy, yaw=yaw, speed=0.0, peak_wheel_speed=0.0)
    timed = with_turns(scn, cfg, base, scn.robots[i], [])
    added = len(timed.xy) - len(xy)
    if added == 0:
        return xy, yaw, 0
    start_turn = 0
    while start_turn < len(timed.xy) - 1 and np.array_equal(timed.xy[start_turn + 1], xy[0]) \
            and timed.yaw[start_turn + 1] != timed.yaw[start_turn]:
        start_turn += 1
    at_start = np.all(xy[1:] == xy[0], axis=1)
    still = len(at_start) if np.all(at_start) else int(np.argmin(at_start))
    drop = min(still, start_turn)
    keep = np.ones(len(timed.xy), dtype=bool)
    keep[start_turn + 1: start_turn + 1 + drop] = False
    return timed.xy[keep], timed.yaw[keep], start_turn - drop


class TurningCoordinator(coordination.Coordinator):
    """The fleet coordinator, giving velocity-tuned motions back the turns in place of their robot.

    ``turns_of(i, xy, yaw) -> (xy, yaw, delayed samples)`` restores them; a motion that the restored start
    turn delays into another robot counts as blocked (the coordinator then tries other priorities).
    """

    def __init__(self, first, detour: Callable, settings: coordination.Settings,
                 progress: Optional[Callable[[str], None]], turns_of: Callable,
                 smooth: Optional[Callable] = None) -> None:
        super().__init__(first, detour, settings, progress, smooth)
        self.turns_of = turns_of

    def place(self, i: int, others: list, other_goals: np.ndarray, before=None):
        got = super().place(i, others, other_goals, before)
        if not isinstance(got, coordination.Placed) or got.xy is got.option.solo_xy:
            return got  # the solo timing (of the first choice or a detour) has its turns already
        xy, yaw, delayed = self.turns_of(i, got.xy, got.yaw)
        if delayed and not coordination.clear_of(xy, others, self.cfg.distance):
            return coordination.Blocked(tuple(xy[0]), -1, 0)
        return coordination.Placed(xy, yaw, got.option, got.waited + delayed, got.notes)


def smoother(scn: Scenario) -> Callable:
    """The coordinator's ``smooth`` (:class:`.coordination.Coordinator`): the spline through an option's polyline
    vertices and its deviation from them (:func:`.smoothing.vertex_spline`), or None when the polyline's exact
    clearance less that deviation is below the safety radius (the spline could come too close to an obstacle
    or wall; the polyline is used)."""
    r_safe = scn.safety_radius

    def smooth(option: coordination.Option):
        curve, deviation = smoothing.vertex_spline(option.curve)
        if option.clearance - deviation < r_safe - 1e-9:
            return None
        return curve, deviation

    return smooth
