"""Closed-loop runs of the whole controller logic (session) on a timed plan, and its turn-in-place errors.

Pure numpy, no ROS. Unlike :mod:`mrnav_controller.evaluation.tracking` (one
tracking law on a position reference), this runs a
:class:`mrnav_controller.control.session.TrackingSession`, the controller
node's own logic: the plan's turns in place (start and goal yaw) are tracked by
the in-place rotation law, the rest by the tracking controller, exactly as in
the graph. The robot model is :func:`mrnav_sim.model.kinematics.step`; with
``disturbances`` the commands go through the simulator's disturbance core and
the session sees the odometry estimate (as in :func:`.tracking.simulate`).

Errors reported (:func:`turn_metrics`), against the true pose:

- ``max_position_error_m``: largest distance to the timed reference pose;
- ``max_turn_position_error_m``: the same, only at samples whose reference step is a
  turn in place (the robot should stay on the spot);
- ``max_turn_end_yaw_error_rad``: largest heading error at the first sample after each turn
  (where the turn should be complete);
- ``max_path_deviation_m``: largest distance to the reference polyline (the path, whatever the
  timing);
- ``final_yaw_error_rad``: heading at the end minus the reference's last heading (the goal yaw).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrnav_sim.model.geometry import point_segment_distance
from mrnav_sim.model.kinematics import RobotParams, step, wrap_angle
from mrnav_sim.model.turn_errors import turn_errors
from mrnav_sim.sim.disturbances import Actuators, Disturbances, Odometry

from mrnav_controller.control.session import Plan, State, TrackingSession


@dataclass
class SessionRun:
    """One run: ``t`` (K,) [s], ``poses`` (K, 3) true poses, ``ref_poses`` (K, 3) the references compared
    against, ``turning`` (K,) bool (reference step is a turn in place), ``commands`` (K, 2) [m/s],
    ``states`` (K,) session states, ``path`` (M, 2) the plan's positions [m]."""

    t: np.ndarray
    poses: np.ndarray
    ref_poses: np.ndarray
    turning: np.ndarray
    commands: np.ndarray
    states: np.ndarray
    path: np.ndarray

    @property
    def reached(self) -> bool:
        return bool(len(self.states)) and int(self.states[-1]) == int(State.GOAL_REACHED)


def simulate_session(session: TrackingSession, plan: Plan, initial_pose: np.ndarray, params: RobotParams, dt: float,
                     disturbances: Disturbances | None = None, extra_time: float = 10.0) -> SessionRun:
    """Run ``session`` on ``plan`` from ``initial_pose`` (3,) [m, m, rad] at rest until GOAL_REACHED, or
    ``extra_time`` [s] past the plan's end."""
    session.set_plan(plan)
    t_end = float(plan.stamps[-1]) + extra_time
    t = float(plan.stamps[0])
    pose = np.asarray(initial_pose, dtype=float).copy()
    estimate = pose.copy()
    measured = np.zeros(2)
    disturbed = disturbances is not None and disturbances.active
    if disturbed:
        actuators = Actuators.from_config(disturbances, 1, dt)
        odometry = Odometry.from_config(disturbances, 1, dt)
    rows: dict = {k: [] for k in ("t", "poses", "ref", "turning", "cmd", "state")}
    n_turn = len(session.turning)
    while True:
        i = int(np.floor((t - session.t0) / dt + 0.5))
        out = session.update(t, estimate, measured)
        rows["t"].append(t)
        rows["poses"].append(pose.copy())
        rows["ref"].append(out.ref_pose if out.ref_pose is not None else np.full(3, np.nan))
        rows["turning"].append(bool(0 <= i < n_turn and session.turning[i]) and out.state == State.TRACKING)
        rows["cmd"].append(out.wheel_speeds.copy())
        rows["state"].append(int(out.state))
        if out.state in (State.GOAL_REACHED, State.FAULT) or t > t_end:
            break
        if disturbed:
            ground = actuators.apply(out.wheel_speeds[None, :])
            measured = actuators.wheels[0].copy()
            pose = step(pose, ground[0], dt, params)
            estimate = odometry.observe(pose[None, :])[0]
        else:
            measured = out.wheel_speeds.copy()
            pose = step(pose, measured, dt, params)
            estimate = pose.copy()
        t += dt
    return SessionRun(t=np.array(rows["t"]), poses=np.array(rows["poses"]), ref_poses=np.array(rows["ref"]),
                      turning=np.array(rows["turning"]), commands=np.array(rows["cmd"]),
                      states=np.array(rows["state"]), path=np.asarray(plan.xy, dtype=float))


def path_deviation(xy: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance [m] of each point of ``xy`` (K, 2) to the polyline ``path`` (M, 2)."""
    path = np.asarray(path, dtype=float)
    keep = np.concatenate([[True], np.any(np.diff(path, axis=0) != 0, axis=1)])
    path = path[keep]
    if len(path) < 2:
        return np.hypot(*(xy - path[0]).T)
    a, b = path[:-1], path[1:]
    out = np.empty(len(xy))
    for k, p in enumerate(xy):
        out[k] = float(np.min(point_segment_distance(np.broadcast_to(p, a.shape), a, b)))
    return out


def turn_metrics(run: SessionRun) -> dict:
    """The turn-in-place errors of ``run`` (module docstring); None where there is no turn."""
    ok = np.all(np.isfinite(run.ref_poses), axis=1)
    e = run.ref_poses[ok] - run.poses[ok]
    pos = np.hypot(e[:, 0], e[:, 1])
    turn_position, turn_end_yaw = turn_errors(run.ref_poses, run.poses)
    dev = path_deviation(run.poses[:, :2], run.path)
    return {
        "reached": run.reached,
        "duration_s": float(run.t[-1] - run.t[0]),
        "max_position_error_m": float(np.max(pos)) if len(pos) else None,
        "max_turn_position_error_m": turn_position,
        "max_turn_end_yaw_error_rad": turn_end_yaw,
        "max_path_deviation_m": float(np.max(dev)),
        "final_yaw_error_rad": float(wrap_angle(run.ref_poses[ok][-1, 2] - run.poses[-1, 2])) if np.any(ok) else None,
        "max_abs_wheel_speed_mps": float(np.max(np.abs(run.commands))),
    }
