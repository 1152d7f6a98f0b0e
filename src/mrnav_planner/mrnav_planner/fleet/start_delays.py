"""The former start-delay planner (``coordination: start_delays``): robots keep their solo paths and timings and
wait at their starts (:func:`.multirobot.assign_delays`), in priority orders tried in turn, a robot re-planned
around the other robots' starts and goals where no delay works. Kept for comparison (``bench/fleet.py``); the
space-time planner (:mod:`.space_time`) is the default.

No ROS; times in samples of T, lengths in metres.
"""
from __future__ import annotations

import itertools
import math
from typing import Optional

import numpy as np

from mrnav_sim.model.geometry import Circle
from mrnav_sim.model.scenario import Scenario

from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError
from mrnav_planner.fleet import multirobot
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.path.solo import Single, plan_single


def plan_delays(scn: Scenario, cfg: PlannerConfig, model: SafeModel, singles: list, seed: int) -> tuple:
    """Start delays [samples] (one per robot, scenario order) that keep the solo references ``singles``
    (:class:`.path.solo.Single`, re-planned in place where needed) apart, and the plan's notes: the
    priority orders tried in turn (scenario order, reversed, then permutations), a robot that no delay up
    to ``cfg.max_delay`` keeps apart re-planned once around the other robots' starts and goals; raises
    :class:`PlanningError` naming the two robots when no order works."""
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
            new = replan_around(scn, cfg, i, model, np.random.default_rng(seed + 7919 * (i + 1)), singles[i])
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
    return delays, notes


def replan_around(scn: Scenario, cfg: PlannerConfig, index: int, base: SafeModel, rng: np.random.Generator,
                  previous: Single) -> Optional[Single]:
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
        single = plan_single(scn, cfg, task, model, obstacles, rng)
    except PlanningError:
        return None
    single.seconds += previous.seconds
    single.notes.append("re-planned around the other robots' starts and goals")
    return single
