"""A fleet no one-phase attempt places, planned in two phases (:mod:`.fleet.step_aside`): some robots first step
aside, from starts that are other robots' goals (:func:`in_two_phases`) or into bays beside their paths
(:func:`in_bay_phases`), then every robot drives to its goal; each phase is a whole plan of its own
(:func:`mrnav_planner.planner.plan`, without a further two-phase attempt inside), and the two are joined, every
robot leaving its rest at the join as soon as its way is clear (:func:`phases_from`).

No ROS; lengths in metres, times in seconds, angles in radians.
"""
from __future__ import annotations

import dataclasses
import re
import time
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.scenario import Scenario

from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError, PlanningTooLarge
from mrnav_planner.fleet import step_aside
from mrnav_planner.fleet.separation import first_conflict
from mrnav_planner.joined_motions import TIMING_NOTES, first_move, joined_timing_notes
from mrnav_planner.path import turns
from mrnav_planner.path.clearance import SafeModel, polyline_length
from mrnav_planner.path.timing import wheel_figures
from mrnav_planner.result import Plan, Reference, RobotPlan


LEAVE_STEP = 0.2  # [s] a robot's rest at the phases' join is cut in multiples of this (step_aside.leave_sooner)
BAY_TRIES = 6  # at most this many choices of robots waiting in bays first (one alone, then two)
BAY_ASIDE = ("waiting aside in a bay", "waits aside in a bay at ({x:.2f}, {y:.2f}) first while others pass")
GOAL_ASIDE = ("stepping aside from starts that are other robots' goals",
              "steps aside to ({x:.2f}, {y:.2f}) first (its start is another robot's goal)")


_FLEET_FIGURES = re.compile(r"(makespan|sum of arrivals) (\d+(?:\.\d+)?) -> (\d+(?:\.\d+)?) s")


def from_join(note: str, join_s: float, robots: int) -> str:
    """A second phase's ``note`` with its fleet figures ("makespan A -> B s", "sum of arrivals A -> B s", counted
    from the join at ``join_s`` [s], as that phase was planned) counted from the start, as the plan's headline is:
    the makespan ``join_s`` later, a sum of arrivals ``robots`` x ``join_s`` more. (A note's "makespan 13.5 -> 11.4
    s" stood beside a headline of 14.8 s.)"""
    def shifted(m: "re.Match") -> str:
        add = join_s if m.group(1) == "makespan" else robots * join_s
        return f"{m.group(1)} {float(m.group(2)) + add:.1f} -> {float(m.group(3)) + add:.1f} s"

    return _FLEET_FIGURES.sub(shifted, note)


def in_two_phases(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seed: int,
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
    staged, why = phases_from(scn, cfg, seed, progress, movers, places)
    if staged is None and paths is not None:
        aside = step_aside.free_places(scn, model, movers, reach, paths)
        if not isinstance(aside, str) and aside != places:
            if progress is not None:
                progress(f"two phases failed ({why}); again, from places out of the other robots' ways")
            again, _ = phases_from(scn, cfg, seed, progress, movers, aside)
            if again is not None:
                return again, None
    return staged, why


def in_bay_phases(scn: Scenario, cfg: PlannerConfig, model: SafeModel, seed: int,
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
        staged, _why = phases_from(scn, cfg, seed, progress, movers, places, BAY_ASIDE)
        if staged is not None:
            return staged, n + 1
    return None, len(tries)


def phases_from(scn: Scenario, cfg: PlannerConfig, seed: int, progress: Optional[Callable[[str], None]],
                movers: list, places: dict, aside: tuple = GOAL_ASIDE) -> tuple:
    """(the plan, None) of the fleet in two phases, the robots ``movers`` stepping aside to ``places`` first (see
    :func:`in_two_phases`), or (None, why). ``aside``: what the movers do first, in the fleet's words and a
    mover's (``GOAL_ASIDE``, ``BAY_ASIDE``)."""
    from mrnav_planner import planner  # (each phase is a whole plan)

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
        t0 = time.perf_counter()
        one = planner.plan(step_aside.first_phase(scn, places), seed, inner, phase(1))
        if inner.coordination_time_limit > 0:  # the second phase gets what the first left of the limit
            rest = inner.coordination_time_limit - (time.perf_counter() - t0)
            if rest <= 0:
                return None, f"coordination_time_limit spent in the first phase ({names} {aside[0]})"
            inner = dataclasses.replace(inner, coordination_time_limit=rest)
        dt = scn.sample_time
        ends = [step_aside.full_motion(int(round(r.reference.t[0] / dt)), r.reference.xy, r.reference.yaw)
                for r in one.robots]
        two = planner.plan(step_aside.second_phase(scn, places, [float(e[1][-1]) for e in ends]), seed,
                           dataclasses.replace(inner, turn_threshold=min(cfg.turn_threshold, step_aside.TURN_THRESHOLD)),
                           phase(2))
    except PlanningTooLarge:
        raise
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
        k0 = first_move(xy, yaw)
        xy, yaw = xy[k0:], yaw[k0:]
        k = np.arange(len(xy))
        peak, step = wheel_figures(xy, yaw, dt, scn.robot)
        notes_i = [n for n in b.notes if not n.startswith(TIMING_NOTES)]  # (the phase's timing: said anew below)
        waypoints = b.waypoints
        if i in places:
            x, y = places[i]
            there = np.flatnonzero(np.all(np.abs(xy - (x, y)) <= 1e-9, axis=1))  # (xy: from its first move on)
            then = k0 + (int(there[-1]) if len(there) else 0)  # [samples] it leaves its place
            notes_i = [aside[1].format(x=x, y=y) + f", then drives to its goal from {then * dt:.1f} s"] + \
                [f"stepping aside: {n}" for n in a.notes if not n.startswith(TIMING_NOTES)] + \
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
        [f"driving to the goals (the second phase from the join at {at * dt:.1f} s, as planned before the waits were "
         f"shortened; its makespans and sums of arrivals counted from the start): "
         f"{from_join(n, at * dt, len(two.robots))}" for n in two.notes]
    return Plan(scenario=scn.name, seed=int(seed), robots=tuple(robots), notes=tuple(notes)), None
