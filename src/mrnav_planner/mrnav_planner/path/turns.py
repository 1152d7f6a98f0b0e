"""Turns in place at the start and the goal of a timed reference (start and goal yaw).

A differential-drive robot whose heading differs from its path's first
direction by more than ``turn_threshold`` turns on the spot first; one given a
goal yaw turns on the spot at the goal last. A turn is a run of samples at one
position whose yaw changes with a raised-cosine turn-rate profile (the
profile of :func:`.timing.arc_length_profile`, applied to the angle): the turn
rate rises from 0 to ``w`` as ``w (1 - cos(pi t / t_r)) / 2``, stays at ``w``
and falls back symmetrically. Its peak wheel rim speed is ``w l / 2`` (``l``
the wheel base) and its peak wheel acceleration ``w l / 2 * pi / (2 t_r)``;
``w`` is lowered until both are within the limits.

The samples are appended to the reference's arrays, so the fleet coordination
sees the turn as time the robot spends at its start (or goal) position.
Pure numpy, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, wrap_angle

from mrnav_planner.path.timing import Timed, arc_length_profile


@dataclass(frozen=True)
class TurnLimits:
    """Limits of a turn in place: ``turn_rate`` [rad/s] (nominal peak), ``ramp_time`` [s] of the raised-cosine
    ramps, ``max_acceleration`` [m/s^2] of a wheel rim, ``robot`` (wheel base and wheel-speed limit)."""

    turn_rate: float
    ramp_time: float
    max_acceleration: float
    robot: RobotParams

    def peak_turn_rate(self) -> float:
        """Largest turn rate [rad/s] within ``turn_rate``, the wheel-speed and the wheel-acceleration limits."""
        half = 0.5 * self.robot.wheel_base
        by_speed = self.robot.max_wheel_speed / half
        by_accel = self.max_acceleration * 2.0 * self.ramp_time / (math.pi * half)
        return min(self.turn_rate, by_speed, by_accel)


START_TURN_NOTE = "turns in place at the start to face along its path"
GOAL_TURN_NOTE = "turns in place at the goal to its goal yaw"


def turn_notes(xy: np.ndarray, yaw: np.ndarray) -> list:
    """The notes of the turns in place a reference ``xy`` (K, 2) [m], ``yaw`` (K,) [rad] holds: at the start (its
    heading changes before it first moves) and at the goal (after it last moves); as :func:`with_turns` words
    them."""
    moving = np.flatnonzero(np.any(np.diff(xy, axis=0) != 0.0, axis=1))
    turning = np.abs(np.asarray(wrap_angle(np.diff(yaw)), dtype=float)) > 0.0
    if not len(moving):
        return [START_TURN_NOTE] if turning.any() else []
    notes = []
    if turning[:moving[0]].any():
        notes.append(START_TURN_NOTE)
    if turning[moving[-1] + 1:].any():
        notes.append(GOAL_TURN_NOTE)
    return notes

def turn_profile(yaw_from: float, yaw_to: float, dt: float, limits: TurnLimits) -> np.ndarray:
    """Headings (R+1,) [rad] every ``dt`` [s] turning the short way from ``yaw_from`` to ``yaw_to``.

    Sample 0 is ``yaw_from``, sample R is ``yaw_from + wrap(yaw_to - yaw_from)`` (unwrapped: the
    headings change continuously); R >= 2.
    """
    delta = float(wrap_angle(yaw_to - yaw_from))
    angle = arc_length_profile(abs(delta), dt, limits.peak_turn_rate(), limits.ramp_time)
    return yaw_from + math.copysign(1.0, delta) * angle


def turn_peak_wheel_speed(yaws: np.ndarray, dt: float, robot: RobotParams) -> float:
    """Largest wheel rim speed [m/s] of a turn in place through ``yaws`` (every ``dt`` [s])."""
    if len(yaws) < 2:
        return 0.0
    return float(np.max(np.abs(np.diff(yaws))) / dt * 0.5 * robot.wheel_base)


def add_turns(timed: Timed, dt: float, limits: TurnLimits, start_yaw: Optional[float], goal_yaw: Optional[float],
              threshold: float) -> tuple[Timed, list]:
    """``timed`` with a turn in place before it (start) and after it (goal), where needed.

    Parameters
    ----------
    timed : Timed
        The reference along the path, yaw = the path's tangent.
    dt : float
        Sample time [s].
    limits : TurnLimits
    start_yaw, goal_yaw : float [rad] or None
        None: no turn at that end. The start turn is added only when ``start_yaw`` differs from the
        path's first direction by more than ``threshold`` [rad]; the goal turn whenever ``goal_yaw``
        differs from the path's last direction (by more than 1e-6 rad).

    Returns
    -------
    (Timed, notes)
        The samples of the turns repeat the first (last) position; ``s`` repeats 0 (the length).
        ``notes`` says which turns were added.
    """
    notes: list = []
    xy, yaw, s = timed.xy, np.asarray(timed.yaw, dtype=float), timed.s
    peak = timed.peak_wheel_speed
    if start_yaw is not None and abs(float(wrap_angle(yaw[0] - start_yaw))) > threshold:
        turn = turn_profile(float(start_yaw), float(yaw[0]), dt, limits)
        r = len(turn) - 1
        xy = np.vstack([np.repeat(xy[:1], r, axis=0), xy])
        yaw = np.concatenate([turn[:-1], yaw])
        s = np.concatenate([np.zeros(r), s])
        peak = max(peak, turn_peak_wheel_speed(turn, dt, limits.robot))
        notes.append(START_TURN_NOTE)
    if goal_yaw is not None and abs(float(wrap_angle(goal_yaw - yaw[-1]))) > 1e-6:
        turn = turn_profile(float(yaw[-1]), float(goal_yaw), dt, limits)
        r = len(turn) - 1
        xy = np.vstack([xy, np.repeat(xy[-1:], r, axis=0)])
        yaw = np.concatenate([yaw, turn[1:]])
        s = np.concatenate([s, np.full(r, s[-1])])
        peak = max(peak, turn_peak_wheel_speed(turn, dt, limits.robot))
        notes.append(GOAL_TURN_NOTE)
    if not notes:
        return timed, notes
    yaw = np.asarray(wrap_angle(yaw), dtype=float)
    return Timed(s=s, xy=xy, yaw=yaw, speed=timed.speed, peak_wheel_speed=peak, speed_cap=timed.speed_cap), notes

