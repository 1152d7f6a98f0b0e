"""QOPSO planning of a whole scenario: ``plan(scenario, seed) -> Plan``.

Every robot is first planned alone (:mod:`.path.solo`: quarter orbits, PSO, tightening, a smooth timed
reference, exactly checked against obstacles and walls). Several robots, ``coordination: space_time``
(the default, :mod:`.fleet.space_time`): prioritised planning in space and time; each robot keeps its
QOPSO path and solo timing when they are clear of the robots planned before it, otherwise it waits or
slows down along it (:mod:`.fleet.velocity_tuning`), or takes a detour when that arrives clearly
earlier; a robot that cannot be placed moves up the priority order; a neighbourhood search and more
priority orders improve the plan; a fleet that no attempt places, where robots start at other robots' goals,
is planned in two phases (:mod:`.phases`: those robots step aside first, then every robot drives), and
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
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.scenario import Scenario

from mrnav_planner import one_at_a_time
from mrnav_planner import phases
from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError, PlanningTimeout, PlanningTooLarge
from mrnav_planner.fleet import space_time
from mrnav_planner.fleet import start_delays
from mrnav_planner.path import solo
from mrnav_planner.path import turns
from mrnav_planner.path.clearance import SafeModel, exact_clearance, polyline_length
from mrnav_planner.joined_motions import first_move
from mrnav_planner.path.timing import wheel_figures
from mrnav_planner.result import Plan, Reference, RobotPlan

__all__ = ["PlanningError", "Plan", "RobotPlan", "Reference", "plan"]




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
    _check_arguments(scenario, seed, config)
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
        since = time.perf_counter()  # the coordination's start: coordination_time_limit counts from here
        try:
            placed, notes, seconds = space_time.coordinate(scn, cfg, model, singles, seed, progress)
        except (PlanningTimeout, PlanningTooLarge):
            raise
        except PlanningError as exc:
            if not cfg.step_aside:
                raise
            left = _time_left(cfg, since, exc)
            paths = [s.timed.xy for s in singles]
            staged, why = phases.in_two_phases(scn, left(), model, seed, progress, paths)
            tries, moved = 0, None
            if staged is None:
                named = [k for k, r in enumerate(scn.robots) if r.name in (exc.robot, exc.blocker)]
                staged, tries = phases.in_bay_phases(scn, left(), model, seed, progress, paths, named)
            if staged is None:
                staged, moved = one_at_a_time.plan_moves(scn, left(), model, seed, progress, paths)
            elif left(give_up=False) is not None:  # one robot at a time may do better (tight grids mirrored in
                # place): the better of the two
                staged = _better_of(staged, one_at_a_time.plan_moves(
                    scn, left(), model, seed, None, paths, ALTERNATIVE_SEARCH,
                    "no attempt placed the fleet in one phase, and this beats the plan in phases")[0])
            if staged is None:
                said = "" if why is None else (f"; nor in two phases, the robots whose starts are other robots' goals "
                                               f"stepping aside first: {why}")
                if tries:
                    said += f"; nor with one or two robots waiting in a bay first ({tries} tried)"
                said += f"; nor one robot at a time on a roadmap of the free space: {moved}"
                raise PlanningError(exc.robot, exc.reason + said, exc.place, exc.blocker, exc.paths,
                                    exc.also) from None
            return _with_whole_time(_with_own_clearance(staged, scn), time.perf_counter() - t0)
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


def _time_left(cfg: PlannerConfig, since: float, exc: PlanningError) -> Callable:
    """``left(give_up=True)``: ``cfg`` with its ``coordination_time_limit`` cut to what is left of it since ``since``
    (:func:`time.perf_counter`), for the stages after the one-phase attempts failed with ``exc`` (two phases, bays, one
    robot at a time: each is given only the rest); where nothing is left, a :class:`PlanningTimeout` saying so is
    raised (with ``give_up=False``: None is returned). ``cfg`` itself where there is no limit."""
    def left(give_up: bool = True) -> Optional[PlannerConfig]:
        if cfg.coordination_time_limit <= 0:
            return cfg
        rest = cfg.coordination_time_limit - (time.perf_counter() - since)
        if rest > 0:
            return dataclasses.replace(cfg, coordination_time_limit=rest)
        if not give_up:
            return None
        raise PlanningTimeout(exc.robot, f"gave up after {cfg.coordination_time_limit:g} s of coordination (no "
                                         f"attempt placed the fleet in one phase: {exc.reason})", exc.place,
                              exc.blocker, exc.paths, exc.also)
    return left


def _check_arguments(scenario, seed, config) -> None:
    """TypeError naming what ``plan`` was given instead of a Scenario, an integer seed and a PlannerConfig (a dict, a
    file name: read them first)."""
    if not isinstance(scenario, Scenario):
        hint = " (read it first: mrnav_sim.model.scenario.load_scenario(path) or parse_scenario(mapping))" \
            if isinstance(scenario, (dict, str, Path)) else ""
        raise TypeError(f"plan() wants a Scenario, got {type(scenario).__name__}{hint}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TypeError(f"plan() wants an integer seed >= 0, got {seed!r}")
    if config is not None and not isinstance(config, PlannerConfig):
        hint = " (PlannerConfig(**mapping), or mrnav_planner.plan.planner_config(path) for a parameters file)" if isinstance(config, dict) \
            else ""
        raise TypeError(f"plan() wants a PlannerConfig for config, got {type(config).__name__}{hint}")


def _fleet_figures(p: Plan) -> tuple:
    """(makespan, sum of arrivals) [s] of the plan ``p``: the last and the sum of its references' ends."""
    return p.makespan_s, p.sum_of_costs_s


def _better_of(staged: Plan, moved: Optional[Plan]) -> Plan:
    """The plan in phases ``staged``, or the plan one robot at a time ``moved`` where that is better (the smaller
    makespan, then the smaller sum of arrivals, by more than a sample's rounding), with a note saying against what."""
    if moved is None or _fleet_figures(moved) >= tuple(f - 1e-6 for f in _fleet_figures(staged)):
        return staged
    (m0, s0), (m1, s1) = _fleet_figures(staged), _fleet_figures(moved)
    return dataclasses.replace(moved, notes=moved.notes + (
        f"kept instead of the plan in phases (makespan {m0:.1f} s, sum of arrivals {s0:.1f} s, against {m1:.1f} s and "
        f"{s1:.1f} s one robot at a time)",))


def _with_own_clearance(staged: Plan, scn: Scenario) -> Plan:
    """``staged`` (planned in phases or one robot at a time, each part round the other robots' discs) with each robot's
    ``clearance_m`` its reference's exact distance to the scenario's obstacles and walls, as the field says: the parts'
    own figures counted the standing robots' discs (0.203 m reported for a robot 0.602 m from every wall)."""
    bounds = scn.workspace.bounds
    return dataclasses.replace(staged, robots=tuple(
        dataclasses.replace(r, clearance_m=float(exact_clearance(r.reference.xy, bounds, scn.obstacles)))
        for r in staged.robots))


def _with_whole_time(staged: Plan, seconds: float) -> Plan:
    """The two-phase plan ``staged`` with the ``seconds`` [s] the whole planning took (the solo paths and the
    attempts that failed before the phases too, not only the phases' own) shared out among its robots' planning
    times, so that they add up to it as a plan of one phase's do."""
    extra = max(seconds - sum(r.planning_time_s for r in staged.robots), 0.0) / len(staged.robots)
    return dataclasses.replace(staged, robots=tuple(dataclasses.replace(r, planning_time_s=r.planning_time_s + extra)
                                                    for r in staged.robots))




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
        k0 = max(first_move(xy, yaw) - first_move(s.timed.xy, s.timed.yaw), 0)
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
                                curve=p.option.kind, clearance_m=p.option.clearance if p.option.label == "first choice"
                                else float(exact_clearance(xy, scn.workspace.bounds, scn.obstacles)),
                                peak_wheel_speed=peak, notes=tuple(notes_i), peak_wheel_step=step))
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes))
