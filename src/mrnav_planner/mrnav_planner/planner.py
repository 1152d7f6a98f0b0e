"""QOPSO planning of a whole scenario: ``plan(scenario, seed) -> Plan``.

Pipeline for one robot (each step keeps the path collision-free; the checks
named are exact):

1. **Quarter orbits** (:mod:`.quarter_orbits`): a collision-free cell path in
   the inflated-obstacle model (:class:`.clearance.SafeModel`); its
   simplified version gives the waypoints and the PSO bounds.
2. **PSO** (:mod:`.pso`, Eqs. 4-5): moves the interior waypoints, each within
   a square of half width ``pso_bound`` around its QO position, minimising
   length + ``pso_penalty`` x clearance deficit sampled along the path. The QO
   waypoints are particle 0, so the best cost never exceeds the QO path's. The
   result is checked with the exact segment test; if it fails, the QO path is
   kept.
3. **Tightening** (:mod:`.tighten`): convex-hull string pulling within the
   corridor, so the path bends only at the inflated obstacles' corners.
4. **Reference** (:mod:`.smoothing`, :mod:`.timing`): an arc-length cubic
   spline (or the polynomial y(x) option) through the taut path, sampled
   every T at the nominal speed with raised-cosine start and stop. The dense
   timed polyline is checked *exactly* against the original obstacles and
   walls (:func:`.clearance.exact_clearance` >= radius + clearance); when it
   fails, a spline with denser knots and finally the taut polyline itself are
   tried. A reference that fails the check is never returned.

Several robots, ``coordination: space_time`` (the default, :mod:`.coordination`):
prioritised planning in space and time; each robot keeps its QOPSO path and solo
timing when they are clear of the robots planned before it, otherwise it waits
or slows down along it (:mod:`.velocity_tuning`), or takes a detour when that
arrives clearly earlier; a robot that cannot be placed moves up the priority
order. ``coordination: start_delays`` is the former planner
(:mod:`.multirobot`): start delays, re-planning around the other robots'
starts and goals, priority permutations. Either way, when nothing works a
:class:`PlanningError` names the robots (and, for space-time, the place).
"""
from __future__ import annotations

import collections
import dataclasses
from dataclasses import dataclass, field
import itertools
import math
import time
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.geometry import Circle
from mrnav_sim.model.scenario import RobotTask, Scenario

from mrnav_planner.fleet import coordination
from mrnav_planner.fleet import multirobot
from mrnav_planner.fleet import lanes
from mrnav_planner.fleet import neighbourhood
from mrnav_planner.fleet import roundabout
from mrnav_planner.fleet import speculative
from mrnav_planner.path import parallel
from mrnav_planner.path import pso
from mrnav_planner.path import quarter_orbits
from mrnav_planner.path import smoothing
from mrnav_planner.path import timing
from mrnav_planner.path import turns
from mrnav_planner.path.clearance import SafeModel, exact_clearance, polyline_length
from mrnav_sim.model.kinematics import reference_wheel_speeds
from .config import PlannerConfig
from mrnav_planner.path.tighten import tighten


class PlanningError(RuntimeError):
    """A robot has no acceptable path; ``robot`` names it, ``reason`` says why."""

    def __init__(self, robot: str, reason: str):
        self.robot = robot
        self.reason = reason
        super().__init__(f"robot {robot}: {reason}")

    def __reduce__(self):  # rebuilt from (robot, reason) when it comes back from a worker process
        return PlanningError, (self.robot, self.reason)


@dataclass(frozen=True)
class Reference:
    """Timed reference, one sample every T: ``t`` [s] (start delay + k T), ``x``, ``y`` [m], ``yaw`` [rad]."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray

    @property
    def xy(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])


@dataclass(frozen=True)
class RobotPlan:
    """One robot's plan.

    Attributes
    ----------
    name : str
    qo_waypoints : (N, 2) array [m]
        The quarter-orbit cell path (start, cell nodes, goal).
    waypoints : (M, 2) array [m]
        The final (tightened) polyline the reference is built through.
    reference : Reference
    length_m : float
        Length of the timed reference polyline [m].
    planning_time_s : float
        Wall-clock time spent planning this robot [s].
    iterations : int
        PSO iterations used.
    cost_history : tuple of float
        Best PSO cost after each iteration (index 0: initial swarm) [m + penalty].
    start_delay_s : float
        Time the robot waits at its start [s].
    curve : str
        Reference kind actually used (spline, polynomial, polyline).
    clearance_m : float
        Smallest exact distance of the reference polyline to obstacles and walls [m].
    peak_wheel_speed : float
        Largest wheel rim speed needed to follow the reference [m/s].
    notes : tuple of str
        What was done beyond the plain pipeline (fall-backs, re-planning).
    peak_wheel_step : float
        Largest change of a wheel rim speed from one sample of the reference to the next [m/s]: tight turns
        and stops of the reference itself show here (a controller's commands can change no less).
    """

    name: str
    qo_waypoints: np.ndarray
    waypoints: np.ndarray
    reference: Reference
    length_m: float
    planning_time_s: float
    iterations: int
    cost_history: tuple
    start_delay_s: float
    curve: str
    clearance_m: float
    peak_wheel_speed: float
    notes: tuple = ()
    peak_wheel_step: float = 0.0


@dataclass(frozen=True)
class Plan:
    """The plan of a scenario: one :class:`RobotPlan` per robot in scenario order."""

    scenario: str
    seed: int
    robots: tuple
    notes: tuple = field(default=())

    def robot(self, name: str) -> RobotPlan:
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(name)


@dataclass
class _Single:
    name: str
    qo: np.ndarray
    waypoints: np.ndarray
    timed: timing.Timed
    curve: str
    clearance: float
    iterations: int
    history: tuple
    seconds: float
    notes: list


def _fitness(start: np.ndarray, goal: np.ndarray, model: SafeModel, penalty: float, samples: int = 8):
    """Vectorised PSO cost: path length + penalty x summed clearance deficit at sampled points."""
    t = (np.arange(samples) + 0.5)[:, None] / samples

    def cost(x: np.ndarray) -> np.ndarray:
        n_p = x.shape[0]
        w = x.reshape(n_p, -1, 2)
        pts = np.concatenate([np.broadcast_to(start, (n_p, 1, 2)), w, np.broadcast_to(goal, (n_p, 1, 2))], axis=1)
        seg = np.diff(pts, axis=1)
        length = np.sum(np.hypot(seg[..., 0], seg[..., 1]), axis=1)
        probe = (pts[:, :-1, None, :] + t[None, None] * seg[:, :, None, :]).reshape(-1, 2)
        probe = np.vstack([probe, w.reshape(-1, 2)])
        deficit = np.zeros(len(probe))
        if model.polygons:
            deficit += np.maximum(-model.clearance_bound(probe, 0.0), 0.0)
        b = model.box
        deficit += np.maximum(b[0] - probe[:, 0], 0) + np.maximum(probe[:, 0] - b[2], 0) + \
            np.maximum(b[1] - probe[:, 1], 0) + np.maximum(probe[:, 1] - b[3], 0)
        n_probe_each = (pts.shape[1] - 1) * samples
        d1 = deficit[: n_p * n_probe_each].reshape(n_p, -1).sum(axis=1)
        d2 = deficit[n_p * n_probe_each:].reshape(n_p, -1).sum(axis=1)
        return length + penalty * (d1 + d2)

    return cost


def _turn_limits(scn: Scenario, cfg: PlannerConfig) -> turns.TurnLimits:
    return turns.TurnLimits(turn_rate=cfg.turn_rate, ramp_time=cfg.ramp_time, max_acceleration=cfg.max_acceleration,
                            robot=scn.robot)


def _with_turns(scn: Scenario, cfg: PlannerConfig, timed: timing.Timed, task: Optional[RobotTask],
                notes: list) -> timing.Timed:
    """``timed`` with the turns in place that ``task``'s start and goal yaw need (see :mod:`.path.turns`)."""
    if task is None:
        return timed
    timed, added = turns.add_turns(timed, scn.sample_time, _turn_limits(scn, cfg), task.start_yaw, task.goal_yaw,
                                   cfg.turn_threshold)
    notes.extend(added)
    return timed


def _reference(scn: Scenario, cfg: PlannerConfig, path: np.ndarray, obstacles, notes: list,
               task: Optional[RobotTask] = None):
    """Smooth, time and exactly check a reference through ``path``; the first safe candidate wins.

    With ``task``, the reference gets the turns in place of its start and goal yaw."""
    r_safe = scn.safety_radius
    bounds = scn.workspace.bounds
    candidates = []  # built when tried (the first one usually passes)
    if cfg.smoothing == "polynomial":
        poly = smoothing.polynomial_curve(path, cfg.polynomial_degree)
        if poly is not None:
            candidates.append(lambda: poly)
        else:
            notes.append("polynomial y(x) not possible (x not monotone along the path): spline used")
    candidates += [lambda: smoothing.spline_curve(path, 0.25), lambda: smoothing.spline_curve(path, 0.05),
                   lambda: smoothing.polyline_curve(path)]
    first_kind = None
    last_reason = ""
    for k, make in enumerate(candidates):
        curve = make()
        first_kind = first_kind or curve.kind
        try:
            timed = timing.time_curve(curve, scn.sample_time, scn.nominal_speed, scn.robot, cfg.ramp_time,
                                      max_wheel_step=cfg.max_wheel_acceleration * scn.sample_time)
        except timing.TimingError as exc:
            last_reason = str(exc)
            continue
        clear = exact_clearance(timed.xy, bounds, obstacles)
        if clear >= r_safe - 1e-9:
            if k > 0 and curve.kind != first_kind:
                notes.append(f"{first_kind} reference would violate clearance: {curve.kind} used")
            elif k > 0:
                notes.append("spline with denser knots used to keep clearance")
            return _with_turns(scn, cfg, timed, task, notes), curve.kind, clear
        last_reason = f"{curve.kind} reference comes {clear:.4f} m from an obstacle or wall (< {r_safe:.3f} m)"
    raise ValueError(last_reason or "no reference candidate")


def _plan_single(scn: Scenario, cfg: PlannerConfig, task: RobotTask, model: SafeModel, obstacles,
                 rng: np.random.Generator) -> _Single:
    t0 = time.perf_counter()
    notes: list = []
    start = np.asarray(task.start, dtype=float)
    goal = np.asarray(task.goal, dtype=float)
    if math.dist(task.start, task.goal) < 1e-9:  # already there: hold the start for one sample
        yaw0 = float(task.start_yaw or 0.0)
        timed = timing.Timed(s=np.zeros(2), xy=np.array([start, start]), yaw=np.full(2, yaw0), speed=0.0,
                             peak_wheel_speed=0.0)
        notes = ["start equals goal: the reference holds the start"]
        timed = _with_turns(scn, cfg, timed, task, notes)
        return _Single(task.name, np.array([start, goal]), np.array([start, goal]), timed, "polyline",
                       exact_clearance(timed.xy, scn.workspace.bounds, obstacles), 0, (0.0,),
                       time.perf_counter() - t0, notes)
    try:
        qo = quarter_orbits.search(model, start, goal, cfg.qo_radius_step, cfg.qo_refinements, cfg.qo_max_cells)
    except quarter_orbits.NoPathError as exc:
        raise PlanningError(task.name, f"no collision-free path: {exc}") from None
    simple = quarter_orbits.simplify(model, qo.path)
    inner = simple[1:-1]
    iterations, history = 0, (polyline_length(simple),)
    path = simple
    if len(inner):
        lo = np.maximum((inner - cfg.pso_bound).ravel(), np.tile(model.box[:2], len(inner)))
        hi = np.minimum((inner + cfg.pso_bound).ravel(), np.tile(model.box[2:], len(inner)))
        res = pso.minimise(_fitness(start, goal, model, cfg.pso_penalty), lo, hi, rng, x0=inner.ravel(),
                           particles=cfg.pso_particles, max_iterations=cfg.pso_max_iterations,
                           inertia=cfg.pso_inertia, c1=cfg.pso_c1, c2=cfg.pso_c2, tolerance=cfg.pso_tolerance,
                           patience=cfg.pso_patience)
        iterations, history = res.iterations, res.history
        # the best personal best that passes the exact segment test (sampled penalties can miss a corner)
        for k in np.argsort(res.personal_cost, kind="stable"):
            candidate = np.vstack([start, res.personal[k].reshape(-1, 2), goal])
            if res.personal_cost[k] <= history[0] and model.path_free(candidate):
                if k != int(np.argmin(res.personal_cost)):
                    notes.append("PSO global best cuts an obstacle corner: best collision-free particle used")
                path = candidate
                break
        else:
            notes.append("no PSO particle is collision-free: quarter-orbit waypoints kept")
    taut = tighten(model, path)
    if model.path_free(taut):
        path = taut
    try:
        timed, kind, clear = _reference(scn, cfg, path, obstacles, notes, task)
    except ValueError as exc:
        raise PlanningError(task.name, f"no safe reference: {exc}") from None
    return _Single(task.name, qo.path, path, timed, kind, clear, iterations, tuple(float(h) for h in history),
                   time.perf_counter() - t0, notes)


def _solo_paths(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seeds: list,
                progress: Optional[Callable[[str], None]]) -> list:
    """Every robot's path planned alone (:func:`_plan_single`, robot i with the PSO seed ``seeds[i]``), in
    scenario order.

    A fleet of at least ``cfg.solo_workers_from`` robots is planned by ``cfg.solo_workers`` forked worker
    processes (:mod:`.parallel`) when that is more than one: the same paths, since each robot's depends on
    its own seed only. The goal trees the workers build come back into ``model``'s cache, where the
    coordination's detour legs read them. Progress lines (about one a second) come from this process.
    """
    n = len(scn.robots)
    workers = parallel.worker_count(cfg.solo_workers) if n >= cfg.solo_workers_from else 1
    if workers > 1:
        quarter_orbits.prepare_layout(model, cfg.qo_radius_step)  # once, before the workers fork
    t0 = last = time.monotonic()

    def job(i: int):
        before = set(quarter_orbits.cached_trees(model))
        single = _plan_single(scn, cfg, scn.robots[i], model, scn.obstacles, np.random.default_rng(seeds[i]))
        if workers == 1:
            return single, {}
        return single, {k: t for k, t in quarter_orbits.cached_trees(model).items() if k not in before}

    def done(i: int, result) -> None:
        nonlocal last
        quarter_orbits.cached_trees(model).update(result[1])
        if progress is not None and time.monotonic() - last >= 1.0:
            last = time.monotonic()
            progress(f"paths: {i + 1}/{n} robots planned alone, {last - t0:.1f} s"
                     + (f" ({workers} worker processes)" if workers > 1 else ""))

    return [single for single, _trees in parallel.ordered_map(job, n, workers, done)]


def _replan_around(scn: Scenario, cfg: PlannerConfig, index: int, base: SafeModel, rng: np.random.Generator,
                   previous: _Single) -> Optional[_Single]:
    """Re-plan robot ``index`` with the other robots' starts and goals as disc obstacles (None if impossible)."""
    task = scn.robots[index]
    r = scn.robot.radius
    need = 2.0 * r + scn.clearance
    centres = []
    for j, other in enumerate(scn.robots):
        if j == index:
            continue
        for c in (other.start, other.goal):
            if math.dist(c, task.start) >= need and math.dist(c, task.goal) >= need:
                centres.append(c)
    if not centres:
        return None
    model = base.with_discs(np.asarray(centres), r + base.inflation, cfg.polygon_sides)
    obstacles = list(scn.obstacles) + [Circle(center=tuple(c), radius=r) for c in centres]
    try:
        single = _plan_single(scn, cfg, task, model, obstacles, rng)
    except PlanningError:
        return None
    single.seconds += previous.seconds
    single.notes.append("re-planned around the other robots' starts and goals")
    return single


def plan(scenario: Scenario, seed: int = 0, config: Optional[PlannerConfig] = None,
         progress: Optional[Callable[[str], None]] = None) -> Plan:
    """Plan every robot of ``scenario`` with QOPSO; same scenario, seed and config give the same plan.

    ``progress`` (optional) is called with a one-line status about once a second on long work.

    Raises
    ------
    PlanningError
        Naming the robot (or robots) and the reason when some robot has no acceptable path.
    """
    cfg = config or PlannerConfig()
    scn = scenario
    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    rng = np.random.default_rng(seed)
    seeds = [rng.integers(2 ** 63) for _ in scn.robots]  # one per robot, drawn in scenario order
    singles = _solo_paths(scn, cfg, model, seeds, progress)
    if cfg.coordination == "space_time" and len(singles) > 1:
        return _coordinate(scn, cfg, model, singles, seed, progress)
    dt = scn.sample_time
    step = max(1, int(round(cfg.delay_step / dt)))
    max_delay = int(round(cfg.max_delay / dt))
    need = 2.0 * scn.robot.radius + scn.clearance
    notes: list = []
    n = len(singles)
    orders = [list(range(n))]
    if n > 1:
        orders += [list(reversed(range(n)))]
        orders += [list(p) for p in itertools.islice(itertools.permutations(range(n)), 0, 24)
                   if list(p) not in orders]
    delays = [0] * n
    solved = n <= 1
    replanned: set = set()
    for order in orders if n > 1 else []:
        for _ in range(n + 1):
            delays, failures = multirobot.assign_delays([s.timed.xy for s in singles], order, need, step,
                                                        max_delay)
            if not failures:
                solved = True
                break
            i, j, _sep = failures[0]
            if i in replanned:
                break
            replanned.add(i)
            new = _replan_around(scn, cfg, i, model, np.random.default_rng(seed + 7919 * (i + 1)), singles[i])
            if new is None:
                break
            singles[i] = new
        if solved:
            if order != orders[0]:
                notes.append(f"priority order changed to {[scn.robots[i].name for i in order]}")
            break
    if not solved:
        i, j, sep = failures[0]
        raise PlanningError(scn.robots[i].name, f"cannot be kept {need:.3f} m from robot {scn.robots[j].name} "
                                                f"by start delays up to {cfg.max_delay:g} s nor by re-planning "
                                                f"(closest {sep:.3f} m)")
    for i in range(n):
        if delays[i]:
            singles[i].notes.append(f"start delayed by {delays[i] * dt:.1f} s to keep clear of earlier robots")
    robots = []
    for s, d in zip(singles, delays):
        k = np.arange(len(s.timed.s))
        ref = Reference(t=d * dt + k * dt, x=s.timed.xy[:, 0].copy(), y=s.timed.xy[:, 1].copy(),
                        yaw=s.timed.yaw.copy())
        robots.append(RobotPlan(name=s.name, qo_waypoints=s.qo, waypoints=s.waypoints, reference=ref,
                                length_m=polyline_length(s.timed.xy), planning_time_s=s.seconds,
                                iterations=s.iterations, cost_history=s.history, start_delay_s=d * dt,
                                curve=s.curve, clearance_m=s.clearance, peak_wheel_speed=s.timed.peak_wheel_speed,
                                notes=tuple(s.notes),
                                peak_wheel_step=_wheel_figures(s.timed.xy, s.timed.yaw, dt, scn.robot)[1]))
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes))


def _option(single_or_timed, waypoints: np.ndarray, kind: str, clear: float, label: str) -> coordination.Option:
    timed = single_or_timed
    curve = smoothing.polyline_curve(timed.xy)  # the exactly checked reference polyline itself
    cap = None
    if timed.speed_cap is not None:  # the cap along the curve's arc length, at the samples' chord lengths
        grid, speeds = timed.speed_cap
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(timed.xy, axis=0).T))])
        first = np.flatnonzero(np.concatenate([[True], np.diff(chord) > 0.0]))
        cap = (chord[first], np.interp(timed.s[first], grid, speeds))
    return coordination.Option(waypoints=waypoints, curve=curve, solo_xy=timed.xy, solo_yaw=timed.yaw, kind=kind,
                               clearance=clear, speed=max(timed.speed, 1e-6), label=label, speed_cap=cap)


def _leg(cfg: PlannerConfig, model: SafeModel, a: np.ndarray, b: np.ndarray, search: bool = True,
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


def _detour_builder(scn: Scenario, cfg: PlannerConfig, model: SafeModel):
    """The coordinator's path alternatives: via a point, or around discs (robots parked at their goals)."""
    r = scn.robot.radius
    need = 2.0 * r + scn.clearance
    built: dict = {}  # the same request (robot, via, discs, search) builds the same path: built once
    stats: collections.Counter = collections.Counter()  # requests by outcome (for benchmarks and profiles)

    def build(i: int, via, discs: np.ndarray, search: bool = True):
        key = (i, None if via is None else np.asarray(via, dtype=float).tobytes(),
               np.asarray(discs, dtype=float).tobytes(), bool(search))
        stats["requests"] += 1
        if key not in built:
            built[key] = _build(i, via, discs, search)
        else:
            stats["asked again"] += 1
        alt, searched = built[key]
        # a copy: callers relabel the options they keep
        return (None if alt is None else dataclasses.replace(alt)), searched

    def _build(i: int, via, discs: np.ndarray, search: bool = True):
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
            if not (m.points_free(chain[1:-1]).all() and m.segments_free(chain[:-1], chain[1:]).all()):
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
            if straight:  # both legs are their straight segments (what _leg would test again and return)
                first, second = np.array([start, via]), np.array([via, goal])
            else:  # (each leg's straight segment tested just above)
                first = _leg(cfg, m, start, via, search, from_end=True, straight=bool(free[0]))
                second = _leg(cfg, m, via, goal, search, straight=bool(free[1])) if first is not None else None
            if first is None or second is None:
                stats["no path: no leg"] += 1
                return None, not straight
            path = np.vstack([first, second[1:]])
            label = f"detour via ({via[0]:.2f}, {via[1]:.2f})"
        else:
            straight = False
            path = _leg(cfg, m, start, goal)
            if path is None:
                stats["no path: none around the discs"] += 1
                return None, True
            label = "path around the robots parked at their goals"
        try:
            timed, kind, clear = _reference(scn, cfg, path, obstacles, [], task)
        except ValueError:
            stats["no path: no safe reference"] += 1
            return None, not straight
        stats["built" if straight else "built (searched)"] += 1
        return _option(timed, path, kind, clear, label), not straight

    build.stats = stats
    build.built = built  # (a forked search's new builds come back into it, see fleet/speculative.py)
    return build


def coordination_settings(scn: Scenario, cfg: PlannerConfig) -> coordination.Settings:
    """The coordinator's settings for a scenario and planner configuration (fleet planning and re-planning)."""
    need = 2.0 * scn.robot.radius + scn.clearance
    return coordination.Settings(distance=need, dt=scn.sample_time, max_acceleration=cfg.max_acceleration,
                                 max_wait=cfg.max_delay, detour_gain=cfg.detour_gain,
                                 detour_offsets=tuple(sorted({need, *(cfg.detour_offset * f for f in (0.5, 1.0, 2.0, 3.0, 4.5))})),
                                 max_reorders=cfg.max_reorders, time_limit=cfg.coordination_time_limit)


def _tuned_with_turns(scn: Scenario, cfg: PlannerConfig, i: int, xy: np.ndarray, yaw: np.ndarray):
    """A velocity-tuned motion (which lost the turns in place) with them back: (xy, yaw, samples delayed).

    The start turn takes the place of the tuned motion's wait at its start where there is one, so the
    motion is delayed only by the part of the turn longer than that wait.
    """
    base = timing.Timed(s=np.zeros(len(xy)), xy=xy, yaw=yaw, speed=0.0, peak_wheel_speed=0.0)
    timed = _with_turns(scn, cfg, base, scn.robots[i], [])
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


class _TurningCoordinator(coordination.Coordinator):
    """The fleet coordinator, giving velocity-tuned motions back the turns in place of their robot.

    ``turns_of(i, xy, yaw) -> (xy, yaw, delayed samples)`` restores them; a motion that the restored start
    turn delays into another robot counts as blocked (the coordinator then tries other priorities).
    """

    def __init__(self, first, detour: Callable, settings: coordination.Settings,
                 progress: Optional[Callable[[str], None]], turns_of: Callable,
                 smooth: Optional[Callable] = None) -> None:
        super().__init__(first, detour, settings, progress, smooth)
        self.turns_of = turns_of

    def place(self, i: int, others: list, other_goals: np.ndarray):
        got = super().place(i, others, other_goals)
        if not isinstance(got, coordination.Placed) or got.xy is got.option.solo_xy:
            return got  # the solo timing (of the first choice or a detour) has its turns already
        xy, yaw, delayed = self.turns_of(i, got.xy, got.yaw)
        if delayed and not coordination.clear_of(xy, others, self.cfg.distance):
            return coordination.Blocked(tuple(xy[0]), -1, 0)
        return coordination.Placed(xy, yaw, got.option, got.waited + delayed, got.notes)


def _wheel_figures(xy: np.ndarray, yaw: np.ndarray, dt: float, robot) -> tuple[float, float]:
    """(largest wheel rim speed [m/s], largest change of one from a sample to the next [m/s]) of the reference
    ``xy`` (K, 2) [m], ``yaw`` (K,) [rad] every ``dt`` [s] (the wheel speeds that make the model pass through it),
    the robot at rest before and after it."""
    _, wheels = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]), turn_yaw=yaw)
    if not len(wheels):
        return 0.0, 0.0
    rest = np.zeros((1, 2))
    return float(np.max(np.abs(wheels))), float(np.max(np.abs(np.diff(np.vstack([rest, wheels, rest]), axis=0))))


def _smoother(scn: Scenario) -> Callable:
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


def _priority_order(first: list, distance: float, longest_first: bool = True) -> list:
    """Robots whose start lies on other robots' paths first (they must get out of the way), robots
    whose goal lies on other robots' paths last (parked there they would block them), longest solo
    duration first among equals (or shortest first: fewer robots wait for long ones, often a smaller
    sum of arrival times)."""
    from scipy.spatial import cKDTree

    trees = [cKDTree(o.solo_xy) for o in first]

    def on_paths(p, i):
        return sum(1 for j, t in enumerate(trees) if j != i and t.query(p)[0] < distance)

    key = {i: on_paths(o.solo_xy[-1], i) - on_paths(o.solo_xy[0], i) for i, o in enumerate(first)}
    sign = -1 if longest_first else 1
    return sorted(range(len(first)), key=lambda i: (key[i], sign * len(first[i].solo_xy)))


_fleet_cost = neighbourhood.fleet_cost  # (makespan, sum of arrival times) of placed robots [samples]


# a fleet plan whose sum of arrival times exceeds this many times the sum of solo durations gets more orders
_ROUNDS_ABOVE = 1.15


def _longest_waiter_first(coord: coordination.Coordinator, placed: list, order: list, notes: list,
                          rounds: int) -> tuple:
    """Up to ``rounds`` more priority orders, each moving the robot that arrives latest after its solo
    duration to the front of the best order so far; each run stops as soon as it cannot beat the plan in
    hand, and a plan that beats it (:func:`_fleet_cost`, lexicographically) is kept. Returns the best
    (placed, order, notes); never worse than the one given. Runs only while the plan's sum of arrival
    times is above ``_ROUNDS_ABOVE`` times the sum of solo durations."""
    first = coord.first
    solo_sum = sum(coord.solo_samples(i) for i in range(len(first)))
    tried = [list(order)]
    better = 0
    for _ in range(rounds):
        if _fleet_cost(placed)[1] <= _ROUNDS_ABOVE * solo_sum:
            break
        late = max(order, key=lambda i: len(placed[i].xy) - 1 - coord.solo_samples(i))
        new = [late] + [j for j in order if j != late]
        if new in tried:  # the same plan in hand moves the same robot: nothing new to try
            break
        tried.append(new)
        try:
            got, got_order, got_notes = coord.run(new, bound=_fleet_cost(placed), reorders=2)
        except coordination.CoordinationError:
            continue
        if _fleet_cost(got) < _fleet_cost(placed):
            placed, order, notes, better = got, got_order, got_notes, better + 1
    if better:
        notes = list(notes) + [f"{better} more priority order(s), the robot that waited longest first, "
                               f"beat the first ones"]
    return placed, order, notes


def _two_orders(coord: coordination.Coordinator, order: list, shortest: list, cfg: PlannerConfig) -> tuple:
    """``coord.run(order)`` and, when its final order is not ``shortest``, ``coord.run(shortest, bound=...,
    reorders=2)`` bounded by the first plan's cost (stopped as soon as it cannot beat it): (placed, order,
    notes, the second run's answer or None where it stops); a failing first run raises.

    With ``cfg.search_workers`` above one the second order runs ahead in a forked child meanwhile, without
    the bound (not known yet) nor priority changes; its answer tells what the bounded run returns when
    it placed every robot in that order (:func:`.speculative.bounded_run`), otherwise the bounded run
    runs here after the first: the same answer either way.
    """
    ahead = None
    if parallel.worker_count(cfg.search_workers) > 1 and shortest != order:
        ahead = speculative.fork(coord, lambda: coord.run(shortest, reorders=0),
                                 speculative.coordinator_objects(coord, ()))
    try:
        placed, order, notes = coord.run(order)
        other = None
        if shortest != order:
            child, ahead = ahead, None
            other = _bounded_order(coord, shortest, _fleet_cost(placed), child)
    finally:
        if ahead is not None:
            ahead.drop()
    return placed, order, notes, other


def _bounded_order(coord: coordination.Coordinator, order: list, bound: tuple,
                   child: Optional[speculative.Ahead]) -> Optional[tuple]:
    """``coord.run(order, bound=bound, reorders=2)``, None where it stops; told from ``child`` (the same order
    run ahead without a bound, see :func:`_two_orders`) where its answer can tell."""
    if child is not None:
        try:
            got = speculative.bounded_run(coord, order, speculative.answer(coord, child, speculative.WAIT), bound)
        except speculative.Lost:  # it died, raised (e.g. it needed a priority change) or took too long
            got = speculative.UNKNOWN
        if got is not speculative.UNKNOWN:
            return got
    try:
        return coord.run(order, bound=bound, reorders=2)
    except coordination.CoordinationError:
        return None


def _neighbourhood_search(coord: coordination.Coordinator, placed: list, order: list, notes: list,
                          cfg: PlannerConfig, seed: int) -> tuple:
    """``cfg.neighbourhood_rounds`` rounds of :func:`.neighbourhood.improve` on the fleet plan ``placed`` (made in
    the priority ``order``), seeded with the plan's ``seed``; returns the (placed, notes) it keeps."""
    if not cfg.neighbourhood_rounds:
        return placed, notes
    coord.meeting = True  # detours beside where a waiting robot would meet another one (searched plans only)
    try:
        lns = neighbourhood.improve(coord, placed, cfg.neighbourhood_rounds, cfg.neighbourhood_size, seed,
                                    patience=cfg.neighbourhood_patience, order=order,
                                    workers=parallel.worker_count(cfg.search_workers))
    finally:
        coord.meeting = False
    if not lns.kept:
        return placed, notes
    dt = coord.cfg.dt
    return lns.placed, list(notes) + [
        f"{lns.kept} of {lns.rounds} neighbourhood rounds (a few robots placed again) shortened the plan: makespan "
        f"{lns.before[0] * dt:.1f} -> {lns.after[0] * dt:.1f} s, sum of arrivals {lns.before[1] * dt:.1f} -> "
        f"{lns.after[1] * dt:.1f} s"]


def _alternative(first: list, build: Callable, make: Callable, chains: dict, label: str,
                 bound: Optional[tuple] = None):
    """Coordinate the fleet with robot i on the path through the via points ``chains[i]`` (a list of
    candidate (M, 2) chains, first that builds wins; the others keep their first choice); the placed
    robots and notes, or None when fewer than two such paths build or the fleet cannot be placed
    (or, given ``bound`` = :func:`_fleet_cost` of a plan in hand, cannot beat it: the run stops as
    soon as the robots placed plus the solo durations of the others reach it).
    ``make(options)`` returns the coordinator of the fleet with those first choices."""
    alt_first = list(first)
    for i, candidates in chains.items():
        for vias in candidates:
            alt, _ = build(i, vias, np.zeros((0, 2)), True)
            if alt is not None:
                alt.label = f"{label} ({alt.label})"
                alt_first[i] = alt
                break
    if sum(a is not b for a, b in zip(alt_first, first)) < 2:
        return None
    coord = make(alt_first)
    try:
        floors = [min(len(a.solo_xy), len(b.solo_xy)) - 1 for a, b in zip(first, alt_first)]
        got, _order, notes = coord.run(sorted(range(len(first)), key=lambda i: -len(alt_first[i].solo_xy)),
                                       bound=bound, floors=floors)
    except coordination.CoordinationError:
        return None
    return got, notes


def _roundabout(first: list, build: Callable, settings: coordination.Settings, make: Callable):
    """The fleet alternative where the robots whose straight lines cross at one place pass it on the
    right, on a ring round it (:mod:`.roundabout`; wider rings when a pillar is in the way); (placed,
    notes), or None without such a place or when it cannot be placed."""
    hub = roundabout.find_hub([np.linspace(o.solo_xy[0], o.solo_xy[-1], 200) for o in first], settings.distance,
                              min_robots=max(4, (len(first) + 1) // 2))
    if hub is None:
        return None
    radius = roundabout.ring_radius(settings.distance, len(hub.robots))
    chains = {}
    for i in hub.robots:
        rings = [roundabout.ring_vias(first[i].solo_xy[0], first[i].solo_xy[-1], hub, radius * f)
                 for f in (1.0, 1.25, 1.5, 2.0, 2.5, 3.0)]
        chains[i] = [v for v in rings if v is not None]
    got = _alternative(first, build, make, chains,
                       f"roundabout round ({hub.centre[0]:.2f}, {hub.centre[1]:.2f})")
    if got is None:
        return None
    return got[0], got[1] + [f"{len(hub.robots)} robots pass ({hub.centre[0]:.2f}, {hub.centre[1]:.2f}) on the "
                             f"right, on a ring of {radius:.2f} m or wider (a roundabout), instead of queueing through it"]


def _keep_right(first: list, build: Callable, settings: coordination.Settings, make: Callable,
                bound: Optional[tuple] = None):
    """The fleet alternative where every robot keeps right of its own path by half the required
    distance (:mod:`.lanes`), so robots meeting head-on pass; (placed, notes) or None (also when it
    cannot beat ``bound``, see :func:`_alternative`)."""
    offset = lanes.lane_offset(settings.distance)
    chains = {}
    for i, o in enumerate(first):  # narrower lanes where walls are close (down to 8 mm to spare)
        tries = [lanes.right_lane(o.solo_xy, lanes.lane_offset(settings.distance, m), taper=2.0 * settings.distance)
                 for m in (0.05, 0.02, 0.008)]
        chains[i] = [v for v in tries if v is not None]
    got = _alternative(first, build, make, chains, f"keeps {offset:.2f} m right", bound)
    if got is None:
        return None
    return got[0], got[1] + [f"robots keep {offset:.2f} m right of their paths where the walls allow, to pass "
                             f"robots they meet head-on"]


def _fleet(scn: Scenario, cfg: PlannerConfig, first: list, settings: coordination.Settings, build: Callable,
           smooth: Callable, seed: int, progress: Optional[Callable[[str], None]]) -> tuple:
    """The fleet plan (placed robots, notes) of the first choices ``first`` with ``settings``: the roundabout, the
    priority orders, the neighbourhood search, the lanes (see :mod:`.coordination`); raises
    :class:`.coordination.CoordinationError` when the fleet cannot be placed."""

    def make(options):  # every fleet alternative's coordinator gives tuned motions their turns back
        return _TurningCoordinator(options, build, settings, progress,
                                   lambda i, xy, yaw: _tuned_with_turns(scn, cfg, i, xy, yaw), smooth)

    coord = make(first)
    order = _priority_order(first, settings.distance)
    searched = None  # the plan the neighbourhood search returned (see _neighbourhood_search)
    # robots crossing at one place: the roundabout first; kept at once within 1.3 x the longest solo duration
    ring = _roundabout(first, build, settings, make)
    solo_end = max(len(o.solo_xy) for o in first) - 1
    if ring is not None and _fleet_cost(ring[0])[0] <= 1.3 * solo_end:
        placed, notes = ring
    else:
        # and the other way round (shortest solo duration first), kept when it beats the first order
        shortest = _priority_order(first, settings.distance, longest_first=False)
        try:
            placed, order, notes, other = _two_orders(coord, order, shortest, cfg)
        except coordination.CoordinationError:
            if ring is None:
                raise
            placed, notes = ring
        else:
            if shortest != order:
                if other is not None and _fleet_cost(other[0]) < _fleet_cost(placed):
                    placed, order, notes = other[0], other[1], other[2] + [
                        "priority to robots with shorter solo durations (fewer waits than longest first)"]
            if ring is not None and _fleet_cost(ring[0]) < _fleet_cost(placed):
                placed, notes = ring
            else:
                placed, notes = _neighbourhood_search(coord, placed, order, notes, cfg, seed)
                searched = placed
                placed, order, notes = _longest_waiter_first(coord, placed, order, notes, cfg.order_rounds)
        if _fleet_cost(placed)[0] > 1.3 * solo_end:  # robots queue: try lanes (head-on meetings)
            lane = _keep_right(first, build, settings, make, bound=_fleet_cost(placed))
            if lane is not None and _fleet_cost(lane[0]) < _fleet_cost(placed):
                placed, notes = lane
    if placed is not searched:  # (again) on the plan that beat the searched one
        placed, notes = _neighbourhood_search(coord, placed, order, notes, cfg, seed)
    return placed, notes


def _coordinate(scn: Scenario, cfg: PlannerConfig, model: SafeModel, singles: list, seed: int,
                progress: Optional[Callable[[str], None]]) -> Plan:
    """Space-time coordination of the single-robot plans (see :mod:`.coordination`). A fleet that cannot be placed is
    placed again (with ``cfg.search_late`` > 0, after a failure that is not a timeout): with quarter-orbit detours
    searched for the robots that would arrive more than ``cfg.search_late`` late
    (:attr:`.coordination.Settings.search_late`), then also with robots keeping clear of the starts of robots
    placed after them that they would block (:attr:`.coordination.Settings.keep_starts_clear`), then with every
    robot keeping clear of the starts of all robots placed after it, with up to twice the robot count of priority
    changes (revised prioritised planning, :attr:`.coordination.Settings.avoid_later_starts`); the first that
    places it wins, the same detour cache serving all. Where none does, the first attempt's reason is raised."""
    dt = scn.sample_time
    first = [_option(s.timed, s.waypoints, s.curve, s.clearance, "first choice") for s in singles]
    settings = coordination_settings(scn, cfg)
    t0 = time.perf_counter()
    build = _detour_builder(scn, cfg, model)
    smooth = _smoother(scn)
    late = dataclasses.replace(settings, search_late=cfg.search_late)
    again = [(late, f"with quarter-orbit detours searched for every robot more than {cfg.search_late:g} s late"),
             (dataclasses.replace(late, keep_starts_clear=True),
              f"with quarter-orbit detours searched for every robot more than {cfg.search_late:g} s late and robots "
              f"keeping clear of the starts of robots placed after them"),
             (dataclasses.replace(late, avoid_later_starts=True, max_reorders=2 * len(first)),
              "revised prioritised planning: every robot keeps clear of the starts of all robots placed after it")] \
        if cfg.search_late > 0 else []
    try:
        placed, notes = _fleet(scn, cfg, first, settings, build, smooth, seed, progress)
    except coordination.CoordinationError as exc:
        placed = None
        for k, (variant, how) in enumerate(again if not isinstance(exc, coordination.CoordinationTimeout) else []):
            if progress is not None:
                progress(f"the fleet cannot be placed ({scn.robots[exc.robot].name}); again, {how}")
            try:
                placed, notes = _fleet(scn, cfg, first, variant, build, smooth, seed, progress)
            except coordination.CoordinationTimeout:
                break
            except coordination.CoordinationError:
                continue
            notes = list(notes) + [f"placed on attempt {k + 2}, {how} (the first could not place "
                                   f"{scn.robots[exc.robot].name})"]
            break
        if placed is None:
            name = scn.robots[exc.robot].name
            x, y = exc.place
            if exc.blocker < 0:
                raise PlanningError(name, f"{exc.reason}; robot {name} was next, at ({x:.2f}, {y:.2f}) m") from None
            other = scn.robots[exc.blocker].name
            raise PlanningError(name, f"cannot get past robot {other} near ({x:.2f}, {y:.2f}) m: {exc.reason}") \
                from None
    share = (time.perf_counter() - t0) / len(placed)
    robots = []
    for s, p in zip(singles, placed):
        xy, yaw = p.xy, p.yaw
        moving = np.flatnonzero(np.any(xy != xy[0], axis=1) | (yaw != yaw[0]))  # a turn in place moves too
        k0 = max(int(moving[0]) - 1, 0) if len(moving) else 0
        xy, yaw = xy[k0:], yaw[k0:]
        if len(xy) < 2:
            xy, yaw = np.vstack([xy, xy]), np.concatenate([yaw, yaw])
        k = np.arange(len(xy))
        ref = Reference(t=(k0 + k) * dt, x=xy[:, 0].copy(), y=xy[:, 1].copy(), yaw=yaw.copy())
        peak, step = _wheel_figures(xy, yaw, dt, scn.robot)
        notes_i = list(s.notes)
        if p.option.label != "first choice":
            notes_i.append(f"{p.option.label} instead of the first-choice path, to keep clear of other robots")
        if p.waited:
            notes_i.append(f"waits or slows down along its path ({p.waited * dt:.1f} s at rest) to let others pass")
        if k0:
            notes_i.append(f"start delayed by {k0 * dt:.1f} s to keep clear of other robots")
        robots.append(RobotPlan(name=s.name, qo_waypoints=s.qo, waypoints=p.option.waypoints, reference=ref,
                                length_m=polyline_length(xy), planning_time_s=s.seconds + share,
                                iterations=s.iterations, cost_history=s.history, start_delay_s=k0 * dt,
                                curve=p.option.kind, clearance_m=p.option.clearance,
                                peak_wheel_speed=peak, notes=tuple(notes_i), peak_wheel_step=step))
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes))
