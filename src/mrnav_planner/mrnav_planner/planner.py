"""QOPSO planning of a whole scenario: ``plan(scenario, seed) -> Plan``.

Every robot is first planned alone (:mod:`.path.solo`: quarter orbits, PSO, tightening, a smooth timed
reference, exactly checked against obstacles and walls). Several robots, ``coordination: space_time``
(the default, :mod:`.fleet.space_time`): prioritised planning in space and time; each robot keeps its
QOPSO path and solo timing when they are clear of the robots planned before it, otherwise it waits or
slows down along it (:mod:`.fleet.velocity_tuning`), or takes a detour when that arrives clearly
earlier; a robot that cannot be placed moves up the priority order; a neighbourhood search and more
priority orders improve the plan; a fleet that no attempt places, where robots start at other robots' goals,
is planned in two phases (:mod:`.fleet.step_aside`: those robots step aside first, then every robot drives), and
one that two phases do not place either, one robot at a time (:mod:`.one_at_a_time`: moves found on a roadmap).
``coordination: start_delays`` is the former planner
(:mod:`.fleet.start_delays`): start delays, re-planning around the other robots' starts and goals,
priority permutations. Either way, when nothing works a :class:`PlanningError` names the robots (and,
for space-time, the place).

No ROS; lengths in metres, times in seconds, angles in radians.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.scenario import Scenario

from mrnav_planner import one_at_a_time
from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError, PlanningTimeout
from mrnav_planner.fleet import space_time
from mrnav_planner.fleet import start_delays
from mrnav_planner.fleet import step_aside
from mrnav_planner.fleet.separation import first_conflict
from mrnav_planner.path import solo
from mrnav_planner.path import turns
from mrnav_planner.path.clearance import SafeModel, polyline_length
from mrnav_planner.path.timing import wheel_figures

__all__ = ["PlanningError", "Plan", "RobotPlan", "Reference", "plan"]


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


def _since(progress: Callable[[str], None], t0: float) -> Callable[[str], None]:
    """``progress`` with each line prefixed by the seconds since ``t0`` (``perf_counter``): ``[12.3 s] ...``; marked
    ``timed`` so that the plans of two phases (planned by :func:`plan` itself) keep the outer clock."""
    def timed(text: str) -> None:
        progress(f"[{time.perf_counter() - t0:.1f} s] {text}")
    timed.timed = True
    return timed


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
    t0 = time.perf_counter()
    if progress is not None and not getattr(progress, "timed", False):  # every line with the time since the start
        progress = _since(progress, t0)
    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    rng = np.random.default_rng(seed)
    seeds = [rng.integers(2 ** 63) for _ in scn.robots]  # one per robot, drawn in scenario order
    singles = solo.solo_paths(scn, cfg, model, seeds, progress)
    if cfg.coordination == "space_time" and len(singles) > 1:
        try:
            placed, notes, seconds = space_time.coordinate(scn, cfg, model, singles, seed, progress)
        except PlanningTimeout:
            raise
        except PlanningError as exc:
            if not cfg.step_aside:
                raise
            paths = [s.timed.xy for s in singles]
            staged, why = _in_two_phases(scn, cfg, model, seed, progress, paths)
            tries, moved = 0, None
            if staged is None:
                named = [k for k, r in enumerate(scn.robots) if r.name in (exc.robot, exc.blocker)]
                staged, tries = _in_bay_phases(scn, cfg, model, seed, progress, paths, named)
            if staged is None:
                staged, moved = one_at_a_time.plan_moves(scn, cfg, model, seed, progress, paths)
            else:  # one robot at a time may do better (tight grids mirrored in place): the better of the two
                staged = _better_of(staged, one_at_a_time.plan_moves(
                    scn, cfg, model, seed, None, paths, ALTERNATIVE_SEARCH,
                    "no attempt placed the fleet in one phase, and this beats the plan in phases")[0])
            if staged is None:
                said = "" if why is None else (f"; nor in two phases, the robots whose starts are other robots' goals "
                                               f"stepping aside first: {why}")
                if tries:
                    said += f"; nor with one or two robots waiting in a bay first ({tries} tried)"
                said += f"; nor one robot at a time on a roadmap of the free space: {moved}"
                raise PlanningError(exc.robot, exc.reason + said, exc.place, exc.blocker, exc.paths,
                                    exc.also) from None
            return _with_whole_time(staged, time.perf_counter() - t0)
        return _timed_plan(scn, singles, placed, notes, seconds, seed)
    dt = scn.sample_time
    delays, notes = start_delays.plan_delays(scn, cfg, model, singles, seed)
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
                                peak_wheel_step=wheel_figures(s.timed.xy, s.timed.yaw, dt, scn.robot)[1]))
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes))


ALTERNATIVE_SEARCH = 2.0  # [s] the roadmap search's time for a fleet the phases placed (their plan in hand)


def _fleet_figures(p: Plan) -> tuple:
    """(makespan, sum of arrivals) [s] of the plan ``p``: the last and the sum of its references' ends."""
    ends = [float(r.reference.t[-1]) for r in p.robots]
    return max(ends), sum(ends)


def _better_of(staged: Plan, moved: Optional[Plan]) -> Plan:
    """The plan in phases ``staged``, or the plan one robot at a time ``moved`` where that is better (the smaller
    makespan, then the smaller sum of arrivals, by more than a sample's rounding), with a note saying against what."""
    if moved is None or _fleet_figures(moved) >= tuple(f - 1e-6 for f in _fleet_figures(staged)):
        return staged
    (m0, s0), (m1, s1) = _fleet_figures(staged), _fleet_figures(moved)
    return dataclasses.replace(moved, notes=moved.notes + (
        f"kept instead of the plan in phases (makespan {m0:.1f} s, sum of arrivals {s0:.1f} s, against {m1:.1f} s and "
        f"{s1:.1f} s one robot at a time)",))


def _with_whole_time(staged: Plan, seconds: float) -> Plan:
    """The two-phase plan ``staged`` with the ``seconds`` [s] the whole planning took (the solo paths and the
    attempts that failed before the phases too, not only the phases' own) shared out among its robots' planning
    times, so that they add up to it as a plan of one phase's do."""
    extra = max(seconds - sum(r.planning_time_s for r in staged.robots), 0.0) / len(staged.robots)
    return dataclasses.replace(staged, robots=tuple(dataclasses.replace(r, planning_time_s=r.planning_time_s + extra)
                                                    for r in staged.robots))


_TIMING_NOTES = ("waits or slows down along its path (", "slows down along its path (", "start delayed by ")
"""The starts of a phase's timing notes (its waits, slowing down, start delay): a plan of two phases says its own."""


def _rest_samples(xy: np.ndarray, yaw: np.ndarray) -> int:
    """Samples at rest (neither moving nor turning) of the motion ``xy`` (K, 2) [m], ``yaw`` (K,) [rad] between its
    first and its last move."""
    same = np.all(xy[1:] == xy[:-1], axis=1) & (yaw[1:] == yaw[:-1])
    moving = np.flatnonzero(~same)
    return int(np.count_nonzero(same[moving[0]:moving[-1]])) if len(moving) else 0


def joined_timing_notes(xy: np.ndarray, yaw: np.ndarray, k0: int, dt: float) -> list:
    """The timing notes of a robot's motion joined from several plans (``xy`` (K, 2) [m], ``yaw`` (K,) [rad] from
    its first move on, ``k0`` samples of T = ``dt`` [s] at its start before): its rest along the way, its start
    delay."""
    out = []
    rest = _rest_samples(xy, yaw)
    if rest:
        out.append(f"waits along its way ({rest * dt:.1f} s at rest in all, turns in place not counted) to let others "
                   f"pass")
    if k0:
        out.append(f"start delayed by {k0 * dt:.1f} s to keep clear of other robots")
    return out


def _first_move(xy: np.ndarray, yaw: np.ndarray) -> int:
    """Index of the last sample before the motion (xy (K, 2) [m], yaw (K,) [rad]) first moves or turns (0 if never)."""
    moving = np.flatnonzero(np.any(xy != xy[0], axis=1) | (yaw != yaw[0]))  # a turn in place moves too
    return max(int(moving[0]) - 1, 0) if len(moving) else 0


def _timed_plan(scn: Scenario, singles: list, placed: list, notes: list, seconds: float, seed: int) -> Plan:
    """The :class:`Plan` of the space-time motions ``placed`` (:class:`.fleet.coordination.Placed`, scenario order) of
    the solo plans ``singles``: a robot's reference starts where its solo reference would, one sample before it
    first moves (a turn's first sample holds the heading: the solo reference holds too), and the samples before are
    its start delay; the coordination's ``seconds`` [s] are shared out among the robots' planning times."""
    dt = scn.sample_time
    share = seconds / len(placed)
    robots = []
    for s, p in zip(singles, placed):
        xy, yaw = p.xy, p.yaw
        k0 = max(_first_move(xy, yaw) - _first_move(s.timed.xy, s.timed.yaw), 0)
        xy, yaw = xy[k0:], yaw[k0:]
        if len(xy) < 2:
            xy, yaw = np.vstack([xy, xy]), np.concatenate([yaw, yaw])
        k = np.arange(len(xy))
        ref = Reference(t=(k0 + k) * dt, x=xy[:, 0].copy(), y=xy[:, 1].copy(), yaw=yaw.copy())
        peak, step = wheel_figures(xy, yaw, dt, scn.robot)
        notes_i = list(s.notes)
        if p.option.label != "first choice":  # the turns in place of the path it drives, not of its first choice's
            notes_i = [n for n in notes_i if n not in (turns.START_TURN_NOTE, turns.GOAL_TURN_NOTE)] + \
                turns.turn_notes(p.xy, p.yaw)
            notes_i.append(f"{p.option.label} instead of the first-choice path, to keep clear of other robots")
        if p.waited:
            late = len(p.xy) - len(p.option.solo_xy)  # [samples] after the path it drives at its own speed
            notes_i.append(f"waits or slows down along its path ({p.waited * dt:.1f} s at rest, "
                           f"{max(late, p.waited) * dt:.1f} s later than at its own speed) to let others pass")
        elif (late := len(p.xy) - len(p.option.solo_xy)) > 0:  # slower than its own timing, never at rest
            notes_i.append(f"slows down along its path ({late * dt:.1f} s later than at its own speed, never at rest) "
                           f"to let others pass")
        if k0:
            notes_i.append(f"start delayed by {k0 * dt:.1f} s to keep clear of other robots")
        robots.append(RobotPlan(name=s.name, qo_waypoints=s.qo, waypoints=p.option.waypoints, reference=ref,
                                length_m=polyline_length(xy), planning_time_s=s.seconds + share,
                                iterations=s.iterations, cost_history=s.history, start_delay_s=k0 * dt,
                                curve=p.option.kind, clearance_m=p.option.clearance,
                                peak_wheel_speed=peak, notes=tuple(notes_i), peak_wheel_step=step))
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes))


def _in_two_phases(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seed: int,
                   progress: Optional[Callable[[str], None]], paths: Optional[list] = None) -> tuple:
    """(the plan, None) of a fleet that could not be placed, in two phases (:mod:`.fleet.step_aside`): the robots
    whose starts are other robots' goals step aside to free places first, then every robot drives to its goal from
    there; (None, None) when no robot's start lies within reach (2 radii + clearance + ``REACH_EXTRA``) of another's
    goal, (None, why) when some robot finds no free place or
    a phase cannot be planned. The places are the nearest free ones; where the phases fail from those and
    ``paths`` (each robot's solo path, (K, 2) [m], scenario order) are given, they are tried once more from places
    out of the other robots' ways (:func:`.fleet.step_aside.free_places`: a robot that stepped into the mouth of
    the corridor the other robot comes through blocked it there)."""
    distance = 2.0 * scn.robot.radius + scn.clearance
    reach = distance + step_aside.REACH_EXTRA
    movers = step_aside.blocking_starts(scn, reach)
    if not movers:
        return None, None
    places = step_aside.free_places(scn, model, movers, reach)
    if isinstance(places, str):
        return None, f"no free place for robot {places} within {step_aside.RINGS[-1] * reach:.2f} m of its start"
    staged, why = _phases_from(scn, cfg, seed, progress, movers, places)
    if staged is None and paths is not None:
        aside = step_aside.free_places(scn, model, movers, reach, paths)
        if not isinstance(aside, str) and aside != places:
            if progress is not None:
                progress(f"two phases failed ({why}); again, from places out of the other robots' ways")
            again, _ = _phases_from(scn, cfg, seed, progress, movers, aside)
            if again is not None:
                return again, None
    return staged, why


def _in_bay_phases(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seed: int,
                   progress: Optional[Callable[[str], None]], paths: list, named: list) -> tuple:
    """(the plan, tries) of a fleet that could not be placed, in two phases where one or two robots first drive
    into bays beside their solo paths ``paths`` ((K, 2) [m], scenario order) and wait there while the others pass
    (:func:`.fleet.step_aside.bay_places`, the robots ``named`` by the failure first, at most ``BAY_TRIES``, and
    none begun after ``coordination_time_limit`` [s] of them); (None, tries made) when none plans."""
    reach = 2.0 * scn.robot.radius + scn.clearance + step_aside.REACH_EXTRA
    tries = step_aside.bay_places(scn, model, paths, named, reach, BAY_TRIES)
    t0 = time.perf_counter()
    for n, (movers, places) in enumerate(tries):
        if time.perf_counter() - t0 > cfg.coordination_time_limit:  # the one wall-clock guard, over all the tries
            return None, n
        staged, _why = _phases_from(scn, cfg, seed, progress, movers, places, BAY_ASIDE)
        if staged is not None:
            return staged, n + 1
    return None, len(tries)


LEAVE_STEP = 0.2  # [s] a robot's rest at the phases' join is cut in multiples of this (step_aside.leave_sooner)
BAY_TRIES = 6  # at most this many choices of robots waiting in bays first (one alone, then two)
BAY_ASIDE = ("waiting aside in a bay", "waits aside in a bay at ({x:.2f}, {y:.2f}) first while others pass")
GOAL_ASIDE = ("stepping aside from starts that are other robots' goals",
              "steps aside to ({x:.2f}, {y:.2f}) first (its start is another robot's goal)")


def _phases_from(scn: Scenario, cfg: PlannerConfig, seed: int, progress: Optional[Callable[[str], None]],
                 movers: list, places: dict, aside: tuple = GOAL_ASIDE) -> tuple:
    """(the plan, None) of the fleet in two phases, the robots ``movers`` stepping aside to ``places`` first (see
    :func:`_in_two_phases`), or (None, why). ``aside``: what the movers do first, in the fleet's words and a
    mover's (``GOAL_ASIDE``, ``BAY_ASIDE``)."""
    distance = 2.0 * scn.robot.radius + scn.clearance
    names = ", ".join(scn.robots[i].name for i in movers)
    if progress is not None:
        progress(f"no attempt places the fleet in one phase: planning it in two, {names} {aside[0]} first")
    # (each phase once: no further two-phase attempt inside; a robot stepping aside turns in place where it faces
    # more than a few degrees off its next path, so the joined reference has no jump of heading)
    inner = dataclasses.replace(cfg, step_aside=False)
    if aside is BAY_ASIDE:
        # a bay's phases without the further attempts of searched detours and kept-clear starts (the keeping-right one
        # stays; the last pass searches no detour legs either): up to BAY_TRIES choices of waiters are tried, and
        # each failing phase spent about a second on those attempts (config/tee_junction.yaml 13.4 -> 9.4 s)
        inner = dataclasses.replace(inner, search_late=0.0)
    def phase(k: int) -> Optional[Callable[[str], None]]:  # (a phase's own lines, its attempts numbered afresh)
        if progress is None:
            return None

        def said(text: str) -> None:
            progress(f"phase {k} of 2 ({names} {aside[0]} first): {text}")
        said.timed = getattr(progress, "timed", False)  # (the time since the whole plan's start, not the phase's)
        return said

    try:
        one = plan(step_aside.first_phase(scn, places), seed, inner, phase(1))
        dt = scn.sample_time
        ends = [step_aside.full_motion(int(round(r.reference.t[0] / dt)), r.reference.xy, r.reference.yaw)
                for r in one.robots]
        two = plan(step_aside.second_phase(scn, places, [float(e[1][-1]) for e in ends]), seed,
                   dataclasses.replace(inner, turn_threshold=min(cfg.turn_threshold, step_aside.TURN_THRESHOLD)),
                   phase(2))
    except PlanningError as exc:
        return None, str(exc)
    at = max(len(e[0]) for e in ends) - 1  # the first phase's last arrival [samples]: the second starts then
    for i, r in enumerate(two.robots):
        if i not in places and scn.robots[i].start_yaw is None:
            # a robot that stays through the first phase with no start yaw given starts facing along its path: the
            # second phase's first heading, held from the start (else its heading would jump when it sets off)
            ends[i] = (ends[i][0], np.full(len(ends[i][0]), float(r.reference.yaw[0])))
    motions = []
    for e, r in zip(ends, two.robots):
        got = step_aside.join(e, step_aside.full_motion(int(round(r.reference.t[0] / dt)), r.reference.xy,
                                                        r.reference.yaw), at)
        if got is None:  # pragma: no cover - each phase's robot starts where the one before left it
            return None, f"robot {r.name}'s second phase does not start where its first ends"
        motions.append(got)
    if any(first_conflict(m[0], [o[0] for o in motions[i + 1:]], distance) is not None
           for i, m in enumerate(motions[:-1])):
        return None, "the joined motions come closer than 2 radii + clearance"  # pragma: no cover - at rest there
    # the robots need not all wait for the first phase's last arrival: each leaves its rest there when its way is
    # clear, and then every wait is shortened that outlived its reason
    joined = [len(m[0]) - 1 for m in motions]  # [samples] each robot's arrival, joined as planned
    cut = max(int(round(LEAVE_STEP / dt)), 1)
    motions = step_aside.shorter_waits(step_aside.leave_sooner(motions, at, distance, cut)[0], distance, cut)
    robots = []
    for i, (a, b, (xy, yaw)) in enumerate(zip(one.robots, two.robots, motions)):
        k0 = _first_move(xy, yaw)
        xy, yaw = xy[k0:], yaw[k0:]
        k = np.arange(len(xy))
        peak, step = wheel_figures(xy, yaw, dt, scn.robot)
        notes_i = [n for n in b.notes if not n.startswith(_TIMING_NOTES)]  # (the phase's timing: said anew below)
        waypoints = b.waypoints
        if i in places:
            x, y = places[i]
            there = np.flatnonzero(np.all(np.abs(xy - (x, y)) <= 1e-9, axis=1))  # (xy: from its first move on)
            then = k0 + (int(there[-1]) if len(there) else 0)  # [samples] it leaves its place
            notes_i = [aside[1].format(x=x, y=y) + f", then drives to its goal from {then * dt:.1f} s"] + \
                [f"stepping aside: {n}" for n in a.notes if not n.startswith(_TIMING_NOTES)] + \
                [("turns in place there to face along its path" if n == turns.START_TURN_NOTE else n) for n in notes_i]
            waypoints = np.vstack([a.waypoints, b.waypoints[1:]])
        notes_i += joined_timing_notes(xy, yaw, k0, dt)
        notes_i = list(dict.fromkeys(notes_i))  # (a note of both phases once)
        robots.append(RobotPlan(name=b.name, qo_waypoints=np.vstack([a.qo_waypoints, b.qo_waypoints[1:]])
                                if i in places else b.qo_waypoints, waypoints=waypoints,
                                reference=Reference(t=(k0 + k) * dt, x=xy[:, 0].copy(), y=xy[:, 1].copy(),
                                                    yaw=yaw.copy()),
                                length_m=polyline_length(xy), planning_time_s=a.planning_time_s + b.planning_time_s,
                                iterations=a.iterations + b.iterations, cost_history=b.cost_history,
                                start_delay_s=k0 * dt, curve=b.curve, clearance_m=min(a.clearance_m, b.clearance_m),
                                peak_wheel_speed=peak, notes=tuple(notes_i), peak_wheel_step=step))
    ends = [len(m[0]) - 1 for m in motions]
    notes = [f"placed in two phases: {names} {aside[0]} first (done at {at * dt:.1f} s), then every robot drives "
             f"to its goal (the fleet could not be placed in one)"
             + (f"; waits shortened where the others' motions allow (leaving before the first phase ends too): "
                f"makespan {max(joined) * dt:.1f} -> {max(ends) * dt:.1f} s, sum of arrivals {sum(joined) * dt:.1f} -> "
                f"{sum(ends) * dt:.1f} s" if ends != joined else "")]
    notes += [f"stepping aside: {n}" for n in one.notes] + \
        [f"driving to the goals (the second phase as planned, its times from the join at {at * dt:.1f} s, before the "
         f"waits were shortened): {n}" for n in two.notes]
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes)), None
