"""Mission metrics from the run logs (pure numpy): collisions, separations, clearances, tracking errors.

Definitions (all SI):

- *robot separation*: distance between two robot centres [m], over the
  whole step: both robots move on straight chords between their samples, so
  the closest approach between steps k and k+1 is found exactly (a pair that
  grazes between two samples is not missed); a robot-robot *contact* is a
  separation below two footprint radii.
- *obstacle clearance*: gap between a robot's circular footprint and the
  nearest obstacle or workspace wall, i.e. signed centre distance minus the
  robot radius [m], over the chord from each sample to the next (exact for
  obstacles; for the convex workspace the samples are exact); a
  robot-obstacle (or wall) *contact* is a negative gap. A chord that crosses
  an obstacle counts at least the footprint radius deep.
- tracking errors are over the samples where the controller reported one,
  reference minus robot, in the map frame: ``max_abs_error_*`` against the
  true pose, ``estimate_max_abs_error_*`` against the pose the odometry
  reported (they differ only when the scenario's disturbances make the
  odometry drift or add noise);
- *odometry drift*: distance [m] and yaw difference [rad] between the
  odometry's pose and the true pose; ``max_odom_drift_*`` is the largest;
- *turns in place* (start and goal yaw, :mod:`mrnav_sim.model.turn_errors`):
  ``turn_max_position_error_m`` (largest position error while the reference
  turns on the spot) and ``turn_end_max_abs_yaw_error_rad`` (largest heading
  error right after a turn), null without turns; ``final_yaw_error_rad``: the
  goal yaw minus the robot's final yaw (wrapped), null without a goal yaw.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from mrnav_sim.sim.disturbances import drift_of
from mrnav_sim.model.geometry import min_segment_distance, min_signed_distance, wall_distance
from mrnav_sim.model.kinematics import wrap_angle
from mrnav_sim.launch.run_log import RobotLog
from mrnav_sim.model.scenario import Scenario
from mrnav_sim.model.turn_errors import turn_errors


def _max_abs(values: np.ndarray) -> Optional[float]:
    finite = values[np.isfinite(values)]
    return float(np.max(np.abs(finite))) if finite.size else None


def _max_step(values: np.ndarray) -> Optional[float]:
    """Largest change of any column of ``values`` (K, C) from one step's row to the next (pairs with a missing
    value skipped), None without such a pair."""
    d = np.abs(np.diff(values, axis=0))
    return _max_abs(d) if d.size else None


def obstacle_gaps(obstacles: list, xy: np.ndarray, radius: float) -> np.ndarray:
    """Footprint gap [m] to the nearest obstacle over each step, (K,) for samples ``xy`` (K, 2) [m].

    Entry k covers the chord from sample k to sample k+1 (the last entry its sample alone): the smallest
    signed distance of its end points, and 0 where the chord touches or crosses an obstacle, minus ``radius``.
    """
    if not obstacles:
        return np.full(len(xy), np.inf)
    point = min_signed_distance(obstacles, xy)
    gap = point.copy()
    if len(xy) > 1:
        chord = min_segment_distance(obstacles, xy[:-1], xy[1:])
        gap[:-1] = np.minimum(np.minimum(point[:-1], point[1:]), chord)
    return gap - radius


def closest_approach(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest distance [m] between two robots over each step, (K,) for samples ``a``, ``b`` (K, 2) [m].

    Both move at constant velocity along their chords within a step, so their difference d(s) = d_k +
    s (d_{k+1} - d_k), s in [0, 1], is a segment and the closest approach is its distance to the origin
    (the last entry is the last sample's distance).
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    sep = np.hypot(d[:, 0], d[:, 1])
    if len(d) > 1:
        d0, dd = d[:-1], np.diff(d, axis=0)
        denom = np.sum(dd * dd, axis=1)
        s = np.clip(np.where(denom > 0, -np.sum(d0 * dd, axis=1) / np.where(denom > 0, denom, 1.0), 0.0), 0.0, 1.0)
        closest = d0 + s[:, np.newaxis] * dd
        sep[:-1] = np.minimum(sep[:-1], np.hypot(closest[:, 0], closest[:, 1]))
    return sep


def contacts(scenario: Scenario, logs: list[RobotLog]) -> tuple[list[dict], float, float]:
    """Contacts in the simulation, minimum robot separation [m] and minimum obstacle clearance [m].

    Returns
    -------
    events : list of dict
        One entry per contact episode: ``{"kind": "robot-obstacle"|"robot-wall"|"robot-robot", "robots": [...],
        "t_s": time of the first step of the episode [s], "depth_m": deepest overlap [m]}``.
    min_separation : float
        Smallest centre distance between two robots, between samples included (inf with one robot).
    min_clearance : float
        Smallest footprint gap to an obstacle or wall, between samples included.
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
        for kind, gap in (("robot-obstacle", obstacle_gaps(obstacles, xy, r)),
                          ("robot-wall", wall_distance(scenario.workspace.bounds, xy) - r)):
            min_clearance = min(min_clearance, float(np.min(gap)))
            events += _episodes(gap < 0, gap, t, kind, [log.name])
    min_sep = math.inf
    by_step = [{round(tt / scenario.sample_time): p for tt, p in zip(log.t, log.pose[:, :2])
                if np.all(np.isfinite(p))} for log in logs]
    for i in range(len(logs)):
        for j in range(i + 1, len(logs)):
            common = sorted(set(by_step[i]) & set(by_step[j]))
            if not common:
                continue
            a = np.array([by_step[i][s] for s in common])
            b = np.array([by_step[j][s] for s in common])
            sep = closest_approach(a, b)
            # a gap in the common steps (one robot not logged) is no chord: keep the sample distance there
            gaps = np.flatnonzero(np.diff(common) != 1)
            sep[gaps] = np.hypot(*(a[gaps] - b[gaps]).T)
            min_sep = min(min_sep, float(np.min(sep)))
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
                  missed: int, homing_steps: int = 0) -> dict[str, Any]:
    """The per-robot block of ``metrics.json`` (``homing_steps``: steps driven by the go-to-goal law after the
    reference's end instead of the tracking controller). ``path_length_m`` and ``planning_time_s`` are the
    planner report's, null when its plan ends elsewhere than ``goal`` (a task list's or a served goal: the report
    holds the scenario's plans only)."""
    ends = plan_entry.get("waypoints") or []
    if ends and math.dist(ends[-1][:2], goal) > 1e-3:
        plan_entry = {}
    ok = np.all(np.isfinite(log.pose), axis=1)
    final = log.pose[ok][-1] if np.any(ok) else np.full(3, np.nan)
    final_err = float(math.dist(final[:2], goal)) if np.all(np.isfinite(final[:2])) else None
    wheel = _max_abs(log.cmd)
    est_err = log.ref - log.odom
    est_err[:, 2] = wrap_angle(est_err[:, 2])
    drift_xy, drift_yaw = drift_of(log.odom, log.pose)
    turn_position, turn_end_yaw = turn_errors(log.ref, log.pose)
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
        "max_wheel_command_step_mps": _max_step(log.cmd) or 0.0,
        "missed_deadlines": int(missed),
        "homing_steps": int(homing_steps),
        "estimate_max_abs_error_x_m": _max_abs(est_err[:, 0]),
        "estimate_max_abs_error_y_m": _max_abs(est_err[:, 1]),
        "estimate_max_abs_error_yaw_rad": _max_abs(est_err[:, 2]),
        "max_odom_drift_m": _max_abs(drift_xy) or 0.0,
        "max_odom_drift_yaw_rad": _max_abs(drift_yaw) or 0.0,
        "turn_max_position_error_m": turn_position,
        "turn_end_max_abs_yaw_error_rad": turn_end_yaw,
    }


ARRIVAL_TOLERANCE = 0.02
"""A robot has arrived once it stays within this distance of its goal to the end of the log [m]."""


ARRIVAL_YAW_TOLERANCE = 0.02
"""With a goal yaw, a robot has arrived once its heading also stays within this of where it comes to rest [rad]
(its final turn in place is over; the controller's ``heading_tolerance`` has the same default)."""


def arrival_time(log: RobotLog, goal: tuple[float, float], tolerance: float = ARRIVAL_TOLERANCE,
                 goal_yaw: Optional[float] = None, yaw_tolerance: float = ARRIVAL_YAW_TOLERANCE) -> Optional[float]:
    """First logged time [s] from which the robot stays within ``tolerance`` [m] of ``goal`` (None if never) and,
    when the goal has a yaw (``goal_yaw`` not None), within ``yaw_tolerance`` [rad] of the last logged heading:
    the end of its final turn in place, which the goal's position alone would leave out."""
    return settle_time(log.t, log.pose, goal, goal_yaw, tolerance, yaw_tolerance)


def settle_time(t: np.ndarray, pose: np.ndarray, goal: tuple[float, float], goal_yaw: Optional[float] = None,
                tolerance: float = ARRIVAL_TOLERANCE, yaw_tolerance: float = ARRIVAL_YAW_TOLERANCE
                ) -> Optional[float]:
    """:func:`arrival_time` of times ``t`` (K,) [s] and poses ``pose`` (K, 3) [m, m, rad] (also a task's part of a
    run: the heading it comes to rest at is the last of ``pose``)."""
    ok = np.all(np.isfinite(pose), axis=1) if goal_yaw is not None else np.all(np.isfinite(pose[:, :2]), axis=1)
    if not np.any(ok):
        return None
    t, xy = t[ok], pose[ok, :2]
    off = np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1]) > tolerance
    if goal_yaw is not None:
        yaw = pose[ok, 2]
        off |= np.abs(wrap_angle(yaw - yaw[-1])) > yaw_tolerance
    away = np.flatnonzero(off)
    if len(away) == 0:
        return float(t[0])
    if away[-1] == len(t) - 1:
        return None
    return float(t[away[-1] + 1])


def _final_yaw_error(log: RobotLog, goal_yaw: Optional[float]) -> Optional[float]:
    """Goal yaw minus the last finite logged yaw [rad], wrapped; None without a goal yaw or a pose."""
    yaw = log.pose[:, 2][np.isfinite(log.pose[:, 2])]
    if goal_yaw is None or not len(yaw):
        return None
    return float(wrap_angle(goal_yaw - yaw[-1]))


def _json_number(x: float) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else float(x)


def add_goal_results(metrics: dict, results: Optional[dict]) -> dict:
    """Each robot's ``served_goal_result`` in ``metrics``: how the last goal sent to it at run time (``bringup
    --serve``, the NavigateToPose action) ended, from ``results`` (robot -> "succeeded", "canceled", "aborted", ...;
    the action's last status), or None where it was sent none (and in runs without ``--serve``)."""
    for r in metrics["robots"]:
        r["served_goal_result"] = (results or {}).get(r["name"])
    return metrics


def mission_metrics(scenario: Scenario, logs: list[RobotLog], reached: dict[str, bool], plan_report: dict,
                    missed: dict[str, int], sim_time: float, wall_time: float,
                    homing_steps: Optional[dict[str, int]] = None, task_run: bool = False) -> dict[str, Any]:
    """The whole ``metrics.json`` document (a contract read by other tools). With ``task_run`` (a task list's run)
    no robot has the planner report's ``path_length_m`` and ``planning_time_s``: its plans are those of the robots
    parked at their starts, not of the tasks (also where a robot's last task brings it back to its start)."""
    homing_steps = homing_steps or {}
    events, min_sep, min_clear = contacts(scenario, logs)
    plans = {} if task_run else {r.get("name"): r for r in plan_report.get("robots", [])}
    robots = [robot_metrics(log, scenario.task(log.name).goal, reached.get(log.name, False),
                            plans.get(log.name, {}), missed.get(log.name, 0), homing_steps.get(log.name, 0))
              for log in logs]
    for r, log in zip(robots, logs):
        task = scenario.task(log.name)
        arrived = arrival_time(log, task.goal, goal_yaw=task.goal_yaw) if r["reached_goal"] else None
        r["arrival_time_s"] = None if arrived is None else round(arrived, 9)  # k * T without the float noise
        r["final_yaw_error_rad"] = _final_yaw_error(log, scenario.task(log.name).goal_yaw)
    arrivals = [r["arrival_time_s"] for r in robots]
    complete = bool(arrivals) and all(a is not None for a in arrivals)
    return {
        "scenario": scenario.name,
        "all_reached": bool(robots) and all(r["reached_goal"] for r in robots),
        "collisions": events,
        "min_robot_separation_m": _json_number(min_sep),
        "min_obstacle_clearance_m": _json_number(min_clear),
        "sim_time_s": round(float(sim_time), 9),  # k * T without the float noise (48.4, not 48.400000000000006)
        "wall_time_s": float(wall_time),
        "real_time_factor": float(sim_time / wall_time) if wall_time > 0 else None,
        # last arrival and sum of arrival times [s] (simulated time from the start); null unless all arrived
        "makespan_s": max(arrivals) if complete else None,
        "sum_of_costs_s": round(float(sum(arrivals)), 9) if complete else None,
        "robots": robots,
        "disturbances": scenario.disturbances.as_dict() if scenario.disturbances.active else None,
    }
