"""Tracking errors of the turns in place of a reference (start and goal yaw): pure numpy, no ROS.

A *turn in place* is a reference step that keeps the position and changes the
heading (the planner's start and goal turns, see ``mrnav_planner.path.turns``).
Reported, reference minus robot:

- the largest position error [m] at samples whose reference step is a turn (the robot
  should stay on the spot while it turns);
- the largest heading error [rad] at the sample right after each turn (where the turn
  should be complete).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from mrnav_sim.model.kinematics import wrap_angle

TURN_EPS = 1e-9
"""A reference step whose position moves by at most 1e-12 m and whose heading changes by more than this [rad]
is a turn in place."""


def turn_in_place_steps(poses: np.ndarray) -> np.ndarray:
    """For reference poses (K, 3) [m, m, rad]: (K-1,) bool, step k keeps the position and changes the heading."""
    poses = np.asarray(poses, dtype=float)
    if len(poses) < 2:
        return np.zeros(0, dtype=bool)
    d = np.diff(poses, axis=0)
    still = np.hypot(d[:, 0], d[:, 1]) <= 1e-12
    return still & (np.abs(wrap_angle(d[:, 2])) > TURN_EPS)


def turn_errors(ref: np.ndarray, pose: np.ndarray) -> tuple[Optional[float], Optional[float]]:
    """(largest position error during turns [m], largest |heading error| after a turn [rad]); None without turns.

    Parameters
    ----------
    ref, pose : (K, 3) arrays [m, m, rad]
        Reference and robot poses at the same samples (rows with NaN are left out).
    """
    ok = np.all(np.isfinite(ref), axis=1) & np.all(np.isfinite(pose), axis=1)
    ref, pose = np.asarray(ref, dtype=float)[ok], np.asarray(pose, dtype=float)[ok]
    turning = np.concatenate([turn_in_place_steps(ref), [False]])
    if not np.any(turning):
        return None, None
    e = ref - pose
    pos = np.hypot(e[:, 0], e[:, 1])
    ends = np.flatnonzero(turning[:-1] & ~turning[1:]) + 1
    yaw = np.abs(wrap_angle(e[:, 2]))
    return float(np.max(pos[turning])), (float(np.max(yaw[ends])) if len(ends) else None)


def initial_turn_yaw(xy: np.ndarray, yaw: np.ndarray) -> Optional[float]:
    """The reference's first yaw [rad] when it turns in place before it first moves, else None (sample 0 then
    faces along the first chord, as it always has). ``xy`` (K, 2) [m] and ``yaw`` (K,) [rad]: the reference's
    positions and own headings (``initial_yaw`` and ``turn_yaw`` of ``kinematics.reference_wheel_speeds``)."""
    d = np.diff(xy, axis=0)
    moving = np.hypot(d[:, 0], d[:, 1]) > 1e-12
    first_move = int(np.argmax(moving)) if np.any(moving) else len(moving)
    turns = np.abs(wrap_angle(np.diff(yaw[: first_move + 1]))) > TURN_EPS
    return float(yaw[0]) if np.any(turns) else None
