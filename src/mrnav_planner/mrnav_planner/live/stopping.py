"""A smooth stop along the path a robot is on: the start of every re-planned reference.

From its speed ``v0`` at time ``t_s`` the robot slows along its current track with the planner's
raised-cosine ramp ``v(t) = v0 (1 + cos(pi t / t_r)) / 2`` (peak deceleration ``pi v0 / (2 t_r)``,
zero jerk at both ends) and covers ``v0 t_r / 2`` before it stands still. Position, heading and
speed at ``t_s`` are those of the track, so a controller taking the new reference over at ``t_s``
sees no jump.

Two details keep the wheel speeds of the stop as smooth as the track's own:

* the stop runs along a cubic spline through the track's samples (in time), not along the
  polyline between them: slower than the track, a stop sample would otherwise fall inside a chord
  (no turn) or across a vertex (the whole turn of a sample at once), and the reference wheel speeds
  on a curve would ripple by about ``v0 kappa l / 2`` from one step to the next;
* with ``max_acceleration`` (and the robot's wheel base) the ramp is lengthened until no wheel rim
  speed of the stop changes by more than ``max_acceleration * dt`` from one step to the next,
  including the step into the stop (at most to ``MAX_RAMP_FACTOR`` times the ramp time: where the
  path's own curvature changes the wheel speeds faster, the best ramp tried is kept).

A track that comes to rest on its own sooner than the ramp would stop the robot (it was already stopping: a cancel
or a re-plan just before, a wait, its arrival) is its own stop, up to where it rests: the ramp ran on past that
point, onto the leg after it, and took the corner at speed (a heading jump of 0.56 rad in one sample, 0.67 m/s at
a wheel, where a goal preempted a goal 0.1 s old; or a re-plan refused for a wheel speed beyond the limit).

A robot in the middle of a turn in place at ``t_s`` (the track stands still and its heading
changes) ends the turn the same way: its turn rate ``w0`` falls with the raised cosine, and it
turns on by ``w0 t_r / 2`` before it stands still.

Plain numpy, no ROS; times in seconds, lengths in metres, angles in radians.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from scipy.interpolate import CubicSpline

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds, wrap_angle

from mrnav_planner.live.fleet_table import Track, chord_headings

DENSE = 20
"""Points per sample of the dense curve the stop is interpolated on."""
MAX_RAMP_FACTOR = 3.0
"""A stop ramp is lengthened to at most this many times the ramp time."""
MAX_LENGTHENINGS = 4
"""Ramps tried after the first one."""


def heading_at(track: Track, t: float) -> Optional[float]:
    """The track's heading [rad] at time ``t`` [s]: its published yaw where known (interpolated, the short way
    round), else the chord heading into the sample at or before ``t``; None for a one-sample track without yaw."""
    if track.yaw is not None:
        return float(np.interp(t, track.t, np.unwrap(track.yaw)))
    if len(track.t) < 2:
        return None
    k = int(np.clip(np.searchsorted(track.t, t + 1e-9) - 1, 0, len(track.t) - 1))
    return float(chord_headings(track.xy)[k])


def _ramp(t_r: float, dt: float) -> tuple[int, np.ndarray]:
    """(n, covered (n+1,) [s]) of a raised-cosine ramp of at least ``t_r`` [s] on the sample grid: n samples,
    and the distance covered by t = k dt, k = 0..n, per unit of the starting speed (``v0 * covered`` [m])."""
    n = max(int(math.ceil(t_r / dt - 1e-9)), 1)
    tr = n * dt
    tt = np.arange(n + 1) * dt
    return n, 0.5 * tt + tr / (2.0 * math.pi) * np.sin(math.pi * tt / tr)


def _smooth_ahead(track: Track, t_s: float, dt: float) -> np.ndarray:
    """Dense points (M, 2) [m] of the track from ``t_s`` to its end, on a cubic spline through its samples."""
    horizon = max(int(math.ceil((track.end - t_s) / dt)) + 2, 2)
    knots_t = t_s + np.arange(-3, horizon + 1) * dt
    knots = track.samples(float(knots_t[0]), dt, len(knots_t))
    dense_t = t_s + np.arange((horizon - 1) * DENSE + 1) * (dt / DENSE)
    if len(knots_t) < 4:
        return track.samples(t_s, dt / DENSE, len(dense_t))
    return CubicSpline(knots_t, knots, axis=0)(dense_t)


def wheel_steps(before: np.ndarray, xy: np.ndarray, yaw: np.ndarray, dt: float, robot: RobotParams) -> np.ndarray:
    """Changes [m/s] of the larger-changing reference wheel speed from one step to the next, (K-1,): from the
    step into the switch (``before`` (2, 2) [m]: the two samples before it) to the first step of ``xy``, then along
    ``xy`` (K, 2) [m], with the controller's chord headings (turns in place from ``yaw`` (K,) [rad])."""
    pts = np.vstack([before, xy])
    turn_yaw = np.unwrap(np.concatenate([[yaw[0]] * 2, yaw]))
    _, speeds = reference_wheel_speeds(pts, dt, robot, turn_yaw=turn_yaw)
    return np.max(np.abs(np.diff(speeds[1:], axis=0)), axis=1) if len(speeds) > 2 else np.zeros(0)


def _own_stop(track: Track, t_s: float, dt: float, v0: float, ramp_time: float, rest_speed: float) -> Optional[Track]:
    """The samples every ``dt`` [s] of ``track`` from ``t_s`` [s] to the first one from which it stands still
    (moves less than ``rest_speed`` [m/s] in a step, or ends), when that rest is nearer along it than the shortest
    ramp from ``v0`` [m/s] (``ramp_time`` [s]) would stop; None otherwise. Headings: the track's own."""
    n, frac = _ramp(ramp_time, dt)
    count = min(int(math.ceil(max(track.end - t_s, 0.0) / dt)) + 2, 4 * int(math.ceil(MAX_RAMP_FACTOR * n)) + 2)
    pts = track.samples(t_s, dt, count)
    steps = np.hypot(*np.diff(pts, axis=0).T)
    still = np.flatnonzero(steps < rest_speed * dt)
    if not len(still) or still[0] == 0 or float(np.sum(steps[: still[0]])) >= v0 * frac[-1]:
        return None
    k = int(still[0])
    t = t_s + np.arange(k + 1) * dt
    yaw = (np.array([heading_at(track, float(ti)) for ti in t]) if track.yaw is not None
           else chord_headings(pts[: k + 1], heading_at(track, t_s)))
    return Track(t, pts[: k + 1].copy(), yaw)


def stop_along(track: Track, t_s: float, dt: float, ramp_time: float, rest_speed: float = 1e-4,
               max_acceleration: Optional[float] = None, robot: Optional[RobotParams] = None) -> Track:
    """The samples every ``dt`` [s] from ``t_s`` [s] of a smooth stop along ``track`` (at least one sample).

    Parameters
    ----------
    track : Track
    t_s : float
        Switch time [s] (on the sample grid of the track).
    dt : float
        Sample time [s].
    ramp_time : float
        Shortest ramp [s].
    rest_speed : float
        Below this speed [m/s] (and turn rate [rad/s]) the robot counts as standing still at ``t_s``.
    max_acceleration : float, optional
        Wheel rim acceleration limit [m/s^2]; with ``robot`` the ramp is lengthened to keep it.
    robot : RobotParams, optional

    Returns
    -------
    Track
        Positions and headings (``yaw``) of the stop; its last sample is where the robot stands still. One
        sample when it already stands still at ``t_s``.
    """
    v0 = float(np.hypot(*track.velocity(t_s, dt)))
    p0 = track.position(t_s)
    yaw0 = heading_at(track, t_s)
    limit = None if max_acceleration is None or robot is None else max_acceleration * dt * (1.0 + 1e-6) + 1e-9
    if v0 < rest_speed:
        w0 = 0.0 if yaw0 is None or track.yaw is None else float(wrap_angle(heading_at(track, t_s + dt) - yaw0)) / dt
        if abs(w0) < rest_speed:
            return Track(np.array([t_s]), p0[None], None if yaw0 is None else np.array([yaw0]))
        t_r = ramp_time  # a turn in place in progress: its turn rate falls like a speed
        if limit is not None:
            t_r = max(t_r, math.pi * abs(w0) * 0.5 * robot.wheel_base / (2.0 * max_acceleration))
        n, frac = _ramp(t_r, dt)
        return Track(t_s + np.arange(n + 1) * dt, np.repeat(p0[None], n + 1, axis=0), yaw0 + w0 * frac)
    own = _own_stop(track, t_s, dt, v0, ramp_time, rest_speed)
    if own is not None:  # already stopping, sooner than the ramp would: the ramp would run past its rest
        return own
    dense = _smooth_ahead(track, t_s, dt)
    s_path = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))])
    before = np.array([track.position(t_s - 2.0 * dt), track.position(t_s - dt)])
    best = None
    t_r = ramp_time
    for _ in range(MAX_LENGTHENINGS + 1):
        n, frac = _ramp(t_r, dt)
        s = np.minimum(v0 * frac, s_path[-1])
        xy = np.column_stack([np.interp(s, s_path, dense[:, 0]), np.interp(s, s_path, dense[:, 1])])
        xy[0] = p0
        yaw = chord_headings(xy, yaw0)
        if limit is None:
            return Track(t_s + np.arange(n + 1) * dt, xy, yaw)
        worst = float(np.max(wheel_steps(before, xy, yaw, dt, robot), initial=0.0))
        if best is None or worst < best[0] - 1e-6:
            best = (worst, Track(t_s + np.arange(n + 1) * dt, xy, yaw))
        # the path's own curvature may change the wheel speeds faster than the limit: then a longer ramp
        # does not help, and the best one within MAX_RAMP_FACTOR x ramp_time is kept
        if worst <= limit or t_r >= MAX_RAMP_FACTOR * ramp_time - 1e-9:
            break
        t_r = min(n * dt * min(worst / limit, 2.0) + dt, MAX_RAMP_FACTOR * ramp_time)
    return best[1]
