"""Mission metrics from the run logs (pure numpy): collisions, separations, clearances, tracking errors.

Definitions (all SI):

- *robot separation*: distance between two robot centres at the same step [m];
  a robot-robot *contact* is a separation below two footprint radii.
- *obstacle clearance*: gap between a robot's circular footprint and the
  nearest obstacle or workspace wall, i.e. signed centre distance minus the
  robot radius [m]; a robot-obstacle (or wall) *contact* is a negative gap.
- tracking errors are over the samples where the controller reported one,
  reference minus robot, in the map frame.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from .geometry import min_signed_distance, wall_distance
from .run_log import RobotLog
from .scenario import Scenario


def _max_abs(values: np.ndarray) -> Optional[float]:
    finite = values[np.isfinite(values)]
    return float(np.max(np.abs(finite))) if finite.size else None


def contacts(scenario: Scenario, logs: list[RobotLog]) -> tuple[list[dict], float, float]:
    """Contacts in the simulation, minimum robot separation [m] and minimum obstacle clearance [m].

    Returns
    -------
    events : list of dict
        One entry per contact episode: ``{"kind": "robot-obstacle"|"robot-wall"|"robot-robot", "robots": [...],
        "t_s": first time [s], "depth_m": deepest overlap [m]}``.
    min_separation : float
        Smallest centre distance between two robots (inf with one robot).
    min_clearance : float
        Smallest footprint gap to an obstacle or wall.
    """
    r = scenario.robot.radius
    events: list[dict] = []
    min_clearance = math.inf
    obstacles = list(scenario.obstacles)
    for log in logs:
        ok = np.all(np.isfinite(log.pose[:, :2]), axis=1)
        xy, t = log.pose[ok, :2], log.t[ok]
        if not len(xy):
            continue
        for kind, dist in (("robot-obstacle", min_signed_distance(obstacles, xy) if obstacles else
                            np.full(len(xy), np.inf)), ("robot-wall", wall_distance(scenario.workspace.bounds, xy))):
            gap = dist - r
            min_clearance = min(min_clearance, float(np.min(gap)))
            events += _episodes(gap < 0, gap, t, kind, [log.name])
    min_sep = math.inf
    by_step = [{round(tt / scenario.sample_time): p for tt, p in zip(log.t, log.pose[:, :2])} for log in logs]
    for i in range(len(logs)):
        for j in range(i + 1, len(logs)):
            common = sorted(set(by_step[i]) & set(by_step[j]))
            if not common:
                continue
            a = np.array([by_step[i][s] for s in common])
            b = np.array([by_step[j][s] for s in common])
            sep = np.linalg.norm(a - b, axis=1)
            min_sep = min(min_sep, float(np.nanmin(sep)))
            t = np.asarray(common, dtype=float) * scenario.sample_time
            events += _episodes(sep < 2 * r, sep - 2 * r, t, "robot-robot", [logs[i].name, logs[j].name])
    return events, min_sep, min_clearance


def _episodes(mask: np.ndarray, gap: np.ndarray, t: np.ndarray, kind: str, robots: list[str]) -> list[dict]:
    out = []
    k = 0
    while k < len(mask):
        if mask[k]:
            j = k
            while j + 1 < len(mask) and mask[j + 1]:
                j += 1
            out.append({"kind": kind, "robots": robots, "t_s": float(t[k]), "depth_m": float(-np.min(gap[k:j + 1]))})
            k = j + 1
        else:
            k += 1
    return out


def robot_metrics(log: RobotLog, goal: tuple[float, float], reached: bool, plan_entry: dict[str, Any],
                  missed: int) -> dict[str, Any]:
    """The per-robot block of ``metrics.json``."""
    ok = np.all(np.isfinite(log.pose), axis=1)
    final = log.pose[ok][-1] if np.any(ok) else np.full(3, np.nan)
    final_err = float(math.dist(final[:2], goal)) if np.all(np.isfinite(final[:2])) else None
    wheel = _max_abs(log.cmd)
    return {
        "name": log.name,
        "reached_goal": bool(reached),
        "final_position_error_m": final_err,
        "max_abs_error_x_m": _max_abs(log.err_map[:, 0]),
        "max_abs_error_y_m": _max_abs(log.err_map[:, 1]),
        "max_abs_error_yaw_rad": _max_abs(log.err_map[:, 2]),
        "path_length_m": plan_entry.get("length_m"),
        "planning_time_s": plan_entry.get("planning_time_s"),
        "max_abs_wheel_speed_mps": wheel if wheel is not None else 0.0,
        "missed_deadlines": int(missed),
    }


ARRIVAL_TOLERANCE = 0.02
"""A robot has arrived once it stays within this distance of its goal to the end of the log [m]."""


def arrival_time(log: RobotLog, goal: tuple[float, float], tolerance: float = ARRIVAL_TOLERANCE) -> Optional[float]:
    """First logged time [s] from which the robot stays within ``tolerance`` [m] of ``goal`` (None if never)."""
    ok = np.all(np.isfinite(log.pose[:, :2]), axis=1)
    if not np.any(ok):
        return None
    t, xy = log.t[ok], log.pose[ok, :2]
    away = np.flatnonzero(np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1]) > tolerance)
    if len(away) == 0:
        return float(t[0])
    if away[-1] == len(t) - 1:
        return None
    return float(t[away[-1] + 1])


def _json_number(x: float) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else float(x)


def mission_metrics(scenario: Scenario, logs: list[RobotLog], reached: dict[str, bool], plan_report: dict,
                    missed: dict[str, int], sim_time: float, wall_time: float) -> dict[str, Any]:
    """The whole ``metrics.json`` document (a contract read by other tools)."""
    events, min_sep, min_clear = contacts(scenario, logs)
    plans = {r.get("name"): r for r in plan_report.get("robots", [])}
    robots = [robot_metrics(log, scenario.task(log.name).goal, reached.get(log.name, False),
                            plans.get(log.name, {}), missed.get(log.name, 0)) for log in logs]
    for r, log in zip(robots, logs):
        r["arrival_time_s"] = arrival_time(log, scenario.task(log.name).goal) if r["reached_goal"] else None
    arrivals = [r["arrival_time_s"] for r in robots]
    complete = bool(arrivals) and all(a is not None for a in arrivals)
    return {
        "scenario": scenario.name,
        "all_reached": bool(robots) and all(r["reached_goal"] for r in robots),
        "collisions": events,
        "min_robot_separation_m": _json_number(min_sep),
        "min_obstacle_clearance_m": _json_number(min_clear),
        "sim_time_s": float(sim_time),
        "wall_time_s": float(wall_time),
        "real_time_factor": float(sim_time / wall_time) if wall_time > 0 else None,
        # last arrival and sum of arrival times [s] (simulated time from the start); null unless all arrived
        "makespan_s": max(arrivals) if complete else None,
        "sum_of_costs_s": float(sum(arrivals)) if complete else None,
        "robots": robots,
    }
