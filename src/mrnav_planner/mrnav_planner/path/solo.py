"""One robot planned alone: its QOPSO path and timed reference (the paper's pipeline).

Each step keeps the path collision-free; the checks named are exact:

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
   tried. A reference that fails the check is never returned. Turns in place
   (:mod:`.turns`) are added for a start or goal yaw.

:func:`solo_paths` plans every robot of a scenario so, in worker processes for large fleets. No ROS;
lengths in metres, times in seconds, angles in radians.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.kinematics import wrap_angle
from mrnav_sim.model.scenario import RobotTask, Scenario, task_speed

from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError
from mrnav_planner.path import parallel
from mrnav_planner.path import pso
from mrnav_planner.path import quarter_orbits
from mrnav_planner.path import smoothing
from mrnav_planner.path import timing
from mrnav_planner.path import turns
from mrnav_planner.path.clearance import SafeModel, exact_clearance, polyline_length
from mrnav_planner.path.tighten import tighten

CAP_MARGIN = 0.98  # a fast robot's ramps and slow-downs keep this fraction of max_acceleration (see timed_reference)

@dataclass
class Single:
    """One robot's path planned alone: the quarter-orbit cell path ``qo`` (N, 2) [m], the final polyline
    ``waypoints`` (M, 2) [m], its timed reference ``timed``, the curve kind, the reference's exact clearance
    [m], the PSO ``iterations`` and cost ``history``, the planning wall time ``seconds`` [s] and ``notes``."""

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


def turn_limits(scn: Scenario, cfg: PlannerConfig) -> turns.TurnLimits:
    """The limits of the turns in place: the planner's turn rate, ramp and acceleration, the scenario's robot."""
    return turns.TurnLimits(turn_rate=cfg.turn_rate, ramp_time=cfg.ramp_time, max_acceleration=cfg.max_acceleration,
                            robot=scn.robot)


def with_turns(scn: Scenario, cfg: PlannerConfig, timed: timing.Timed, task: Optional[RobotTask],
                notes: list) -> timing.Timed:
    """``timed`` with the turns in place that ``task``'s start and goal yaw need (see :mod:`.turns`)."""
    if task is None:
        return timed
    timed, added = turns.add_turns(timed, scn.sample_time, turn_limits(scn, cfg), task.start_yaw, task.goal_yaw,
                                   cfg.turn_threshold)
    notes.extend(added)
    return timed


def ramp_time(cfg: PlannerConfig, speed: float) -> float:
    """[s] the raised-cosine speed ramps of a robot of nominal ``speed`` [m/s].

    They peak at pi v / (2 ramp): longer for a fast robot, within max_acceleration. The speed cap's slow-downs
    (tight turns) change speed at that peak too, and their sampled speeds (chord over T) come out up to about 2 %
    above it: so a fast robot's ramp keeps 2 % below the limit (CAP_MARGIN)."""
    if cfg.max_acceleration <= 0:
        return cfg.ramp_time
    return max(cfg.ramp_time, math.pi * speed / (2.0 * CAP_MARGIN * cfg.max_acceleration))


LEAVES_ALONG_NOTE = "leaves its start along its heading"
"""A robot whose heading is off its path's first direction by less than ``turn_threshold`` (no turn in place) is
given a start that leaves along its heading and bends onto the path (:func:`_along_heading`): the reference's
heading then starts at the robot's, where it stepped to the path's at once and the controller closed the step
from rest (0.28 m/s on one wheel in one step, about six times ``max_wheel_acceleration`` x T)."""

ALONG_MIN_RAD = 1e-3
"""[rad] a heading closer than this to the path's first direction needs no bend."""


def path_heading(path: np.ndarray) -> float:
    """[rad] the first direction of the polyline ``path`` (N, 2) (0 when it has no length)."""
    d = next((q - path[0] for q in path[1:] if np.hypot(*(q - path[0])) > 1e-9), np.array([1.0, 0.0]))
    return math.atan2(d[1], d[0])


def _under(value: float, limit: float) -> str:
    """``value`` (< ``limit``) with as few significant digits, 3 at least, as show it under ``limit``: 0.9996 mm reads
    "0.9996", not "1" beside "under 1 mm"."""
    for digits in range(3, 10):
        text = f"{value:.{digits}g}"
        if float(text) < limit:
            return text
    return f"{value:.10g}"


def _along_heading(cfg: PlannerConfig, path: np.ndarray, task: Optional[RobotTask]) -> Optional[float]:
    """The start heading [rad] a reference through ``path`` should leave along: ``task``'s start yaw where it is off
    the path's first direction by more than :data:`ALONG_MIN_RAD` and at most ``turn_threshold`` (beyond it the
    robot turns in place first); None otherwise."""
    if not cfg.start_along_heading or task is None or task.start_yaw is None or len(path) < 2:
        return None
    off = abs(float(wrap_angle(path_heading(np.asarray(path, dtype=float)) - task.start_yaw)))
    return float(task.start_yaw) if ALONG_MIN_RAD < off <= cfg.turn_threshold else None


def timed_reference(scn: Scenario, cfg: PlannerConfig, path: np.ndarray, obstacles, notes: list,
                    task: Optional[RobotTask] = None, min_clearance: Optional[float] = None):
    """Smooth, time and exactly check a reference through ``path``; the first safe candidate wins.

    With ``task``, the reference gets the turns in place of its start and goal yaw. A candidate is safe when it keeps
    ``radius + clearance`` from every obstacle and wall, or ``min_clearance`` [m] where given (a robot that stopped
    a little closer than that, re-planned from where it stands)."""
    r_safe = scn.safety_radius if min_clearance is None else min(scn.safety_radius, min_clearance)
    bounds = scn.workspace.bounds
    candidates = []  # (make, bent) built when tried (the first one usually passes); bent: leaves along the heading
    if cfg.smoothing == "polynomial":
        poly = smoothing.polynomial_curve(path, cfg.polynomial_degree)
        if poly is not None:
            candidates.append((lambda: poly, False))
        else:
            notes.append("polynomial y(x) not possible (x not monotone along the path): spline used")
    along = _along_heading(cfg, path, task)
    if along is not None:  # then: leaving along the robot's heading, no heading step at the start
        candidates += [(lambda: smoothing.spline_curve(path, 0.25, start_heading=along), True),
                       (lambda: smoothing.spline_curve(path, 0.05, start_heading=along), True)]
    candidates += [(lambda: smoothing.spline_curve(path, 0.25), False),
                   (lambda: smoothing.spline_curve(path, 0.05), False), (lambda: smoothing.polyline_curve(path), False)]
    first_kind = None  # of the first candidate that does not bend the start
    plain = -1  # the candidate's place among those
    last_reason = ""
    speed = task_speed(scn, task)
    ramp = ramp_time(cfg, speed)
    for make, bent in candidates:
        curve = make()
        if not bent:
            plain += 1
            first_kind = first_kind or curve.kind
        try:
            timed = timing.time_curve(curve, scn.sample_time, speed, scn.robot, ramp,
                                      max_wheel_step=cfg.max_wheel_acceleration * scn.sample_time)
        except timing.TimingError as exc:
            last_reason = str(exc)
            continue
        clear = exact_clearance(timed.xy, bounds, obstacles)
        if clear >= r_safe - 1e-9:
            if bent:
                notes.append(f"{LEAVES_ALONG_NOTE} ({abs(float(wrap_angle(path_heading(path) - along))):.2f} rad "
                             "off its path's first direction, under turn_threshold)")
            elif plain > 0 and curve.kind != first_kind:
                notes.append(f"{first_kind} reference would violate clearance: {curve.kind} used")
            elif plain > 0:
                notes.append("spline with denser knots used to keep clearance")
            return with_turns(scn, cfg, timed, task, notes), curve.kind, clear
        last_reason = f"{curve.kind} reference comes {clear:.4f} m from an obstacle or wall (< {r_safe:.3f} m)"
    raise ValueError(last_reason or "no reference candidate")


PSO_CORNER_NOTE = "PSO global best cuts an obstacle corner: best collision-free particle used"
"""A robot note kept in the plan's JSON but not printed (the plan command, the planner node's log): the PSO's
fitness samples its segments, so its best can graze a corner the exact test refuses; the best particle that passes
is taken. Most robots of a map with obstacles had it: noise on a user's console, not something to act on."""


def shown_notes(notes) -> list:
    """The robot ``notes`` a console line shows: all but :data:`PSO_CORNER_NOTE`."""
    return [n for n in notes if n != PSO_CORNER_NOTE]


SAME_PLACE_M = 1e-3
"""[m] a start closer than this to its goal is there already: the reference holds the start (and turns to the goal
yaw, if one is given). A goal sent 1 nm from a robot's stop made it turn for about 4 s to face a path of 1 nm."""


def plan_single(scn: Scenario, cfg: PlannerConfig, task: RobotTask, model: SafeModel, obstacles,
                rng: np.random.Generator) -> Single:
    """``task``'s robot alone in ``model`` (the inflated obstacles; ``obstacles`` the true ones, for the exact
    check), PSO drawing from ``rng``; raises :class:`PlanningError` when it has no path or no safe reference."""
    t0 = time.perf_counter()
    notes: list = []
    start = np.asarray(task.start, dtype=float)
    goal = np.asarray(task.goal, dtype=float)
    gap = math.dist(task.start, task.goal)
    if gap < SAME_PLACE_M:  # already there: hold the start for one sample
        yaw0 = float(task.start_yaw or 0.0)
        timed = timing.Timed(s=np.zeros(2), xy=np.array([start, start]), yaw=np.full(2, yaw0), speed=0.0,
                             peak_wheel_speed=0.0)
        notes = ["start equals goal: the reference holds the start" if gap < 1e-9 else
                 f"start {_under(gap * 1000, SAME_PLACE_M * 1000)} mm from the goal (under {SAME_PLACE_M * 1000:g} mm): "
                 "the reference holds the "
                 "start"]
        timed = with_turns(scn, cfg, timed, task, notes)
        return Single(task.name, np.array([start, goal]), np.array([start, goal]), timed, "polyline",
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
                    notes.append(PSO_CORNER_NOTE)
                path = candidate
                break
        else:
            notes.append("no PSO particle is collision-free: quarter-orbit waypoints kept")
    taut = tighten(model, path)
    if model.path_free(taut):
        path = taut
    try:
        timed, kind, clear = timed_reference(scn, cfg, path, obstacles, notes, task)
    except ValueError as exc:
        raise PlanningError(task.name, f"no safe reference: {exc}") from None
    return Single(task.name, qo.path, path, timed, kind, clear, iterations, tuple(float(h) for h in history),
                   time.perf_counter() - t0, notes)


def solo_paths(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seeds: list,
               progress: Optional[Callable[[str], None]]) -> list:
    """Every robot's path planned alone (:func:`plan_single`, robot i with the PSO seed ``seeds[i]``), in
    scenario order.

    A fleet of at least ``cfg.solo_workers_from`` robots is planned by ``cfg.solo_workers`` forked worker
    processes (:mod:`.parallel`) when that is more than one: the same paths, since each robot's depends on
    its own seed only. The goal trees the workers build come back into ``model``'s cache, where the
    coordination's detour legs read them. Progress lines (about one a second) come from this process.
    """
    n = len(scn.robots)
    # (a pool of n at most: the progress line says how many work)
    workers = min(parallel.worker_count(cfg.solo_workers), n) if n >= cfg.solo_workers_from else 1
    if workers > 1:
        quarter_orbits.prepare_layout(model, cfg.qo_radius_step)  # once, before the workers fork
    last = time.monotonic()

    def job(i: int):
        before = set(quarter_orbits.cached_trees(model))
        try:
            single = plan_single(scn, cfg, scn.robots[i], model, scn.obstacles, np.random.default_rng(seeds[i]))
        except PlanningError as exc:  # (every robot is tried: the error names all that have no path)
            single = exc
        if workers == 1:
            return single, {}
        return single, {k: t for k, t in quarter_orbits.cached_trees(model).items() if k not in before}

    def done(i: int, result) -> None:
        nonlocal last
        quarter_orbits.cached_trees(model).update(result[1])
        if progress is not None and time.monotonic() - last >= 1.0:
            last = time.monotonic()
            progress(f"solo paths: {i + 1}/{n} robots planned alone"
                     + (f" ({workers} worker processes)" if workers > 1 else ""))

    singles = [single for single, _trees in parallel.ordered_map(job, n, workers, done)]
    failed = [s for s in singles if isinstance(s, PlanningError)]
    if failed:
        first, others = failed[0], failed[1:]
        raise PlanningError(first.robot, first.reason + "".join(
            f"; robot {e.robot} has none either: {e.reason}" for e in others), also=tuple(e.robot for e in others))
    return singles
