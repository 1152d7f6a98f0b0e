"""Through a rest without stopping: the slow-down into a point and the speed-up out of it, made one speed change.

A robot that drives on along its plan to where the plan rests and is planned on from there (``replan.py``'s
``_drive_on``) slows to a standstill at that point and speeds up again, about 1.5 s at the planner's ramps, even
where the new path leaves it straight on. Here the samples from ``a`` (where it starts slowing down) to ``b`` (where
it is back at speed) are re-timed along the same polyline with one raised-cosine speed change from the speed at
``a`` to the speed at ``b`` (zero jerk at both ends), covering the same distance in fewer samples; the samples
after ``b`` come that much earlier. The positions stay on the reference's own chords (so on the exactly checked
polyline); the headings are interpolated along them by arc length. The caller checks the result against the other
robots and the limits and keeps it only where it passes (:func:`through_rest`'s ``accept``).

Plain numpy, no ROS; lengths in metres, times in seconds, angles in radians.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds

STEP_SLACK = 1.05
"""A blended window's wheel speeds may change per step by up to this many times the acceleration limit's step (or,
where the samples it replaces already step more, by no more than they do)."""


def _speeds(xy: np.ndarray, dt: float) -> np.ndarray:
    return np.hypot(*np.diff(xy, axis=0).T) / dt


def window(xy: np.ndarray, rest: int, reach: int) -> tuple[int, int]:
    """The samples ``(a, b)`` around the rest sample ``rest`` of ``xy`` (K, 2) [m] to re-time: from the last speed
    peak within ``reach`` samples before it to the first one within ``reach`` after it (the ramps' ends)."""
    v = _speeds(xy, 1.0)
    a = max(rest - reach, 1)
    if rest > a:
        a = a + int(np.argmax(v[a:rest]))
    b = min(rest + reach, len(v))
    if b > rest + 1:
        b = rest + 1 + int(np.argmax(v[rest + 1:b]))
    return a, b


def retimed(xy: np.ndarray, yaw: np.ndarray, a: int, b: int, dt: float) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """``xy`` (K, 2) [m] and ``yaw`` (K,) [rad] with samples ``a`` .. ``b`` re-timed by one raised-cosine speed
    change from the speed into ``a`` to the speed out of ``b``; None where that gains no sample."""
    v = _speeds(xy, dt)
    va, vb = float(v[a - 1]), float(v[b]) if b < len(v) else 0.0
    seg = xy[a:b + 1]
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(seg, axis=0).T))])
    length = float(cum[-1])
    if length <= 0.0 or va + vb <= 0.0:
        return None
    n = max(int(round(2.0 * length / ((va + vb) * dt))), 1)
    if n >= b - a:
        return None
    span = n * dt
    tau = np.arange(n + 1) * dt
    s = va * tau + (vb - va) * (tau / 2.0 - span / (2.0 * math.pi) * np.sin(math.pi * tau / span))
    s *= length / s[-1]  # the same distance exactly (the round-off of n)
    keep = np.concatenate([[True], np.diff(cum) > 0.0])  # np.interp wants increasing abscissae
    c, p, h = cum[keep], seg[keep], np.unwrap(yaw[a:b + 1])[keep]
    mid_xy = np.column_stack([np.interp(s, c, p[:, 0]), np.interp(s, c, p[:, 1])])
    mid_yaw = np.interp(s, c, h)
    mid_yaw = mid_yaw - (mid_yaw[0] - yaw[a])  # (unwrap kept the sample at a where it was)
    out_xy = np.vstack([xy[:a], mid_xy, xy[b + 1:]])
    out_yaw = np.concatenate([yaw[:a], mid_yaw, yaw[b + 1:]])
    return out_xy, out_yaw


def largest_wheel_step(xy: np.ndarray, yaw: np.ndarray, dt: float, robot: RobotParams) -> float:
    """The largest change of a reference wheel speed from one step to the next [m/s] (as the controller derives the
    wheel speeds: chord headings, turns in place from ``yaw``)."""
    if len(xy) < 3:
        return 0.0
    _, w = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]), turn_yaw=np.unwrap(yaw))
    return float(np.max(np.abs(np.diff(w, axis=0))))


def through_rest(xy: np.ndarray, yaw: np.ndarray, rest: int, reach: int, dt: float, robot: RobotParams,
                 max_step: float, accept: Callable[[np.ndarray, np.ndarray], bool]):
    """``(xy, yaw, a)``: ``xy`` (K', 2) [m], ``yaw`` (K',) [rad] driven through the rest at sample ``rest`` without
    stopping, the same as before up to sample ``a``; or None.

    None where the robot turns in place there (a heading to change on the spot), where re-timing gains nothing, where
    a wheel speed would change per step by more than ``STEP_SLACK`` times ``max_step`` [m/s] and more than in the
    replaced samples (a corner at the rest too sharp to take at speed), or where ``accept(xy,
    yaw)`` (the caller's check against the other robots and the wheel-speed limit) refuses it."""
    xy, yaw = np.asarray(xy, dtype=float), np.asarray(yaw, dtype=float)
    still = np.all(xy[1:] == xy[:-1], axis=1)
    end = rest
    while end < len(still) and still[end]:
        end += 1
    if end >= len(xy) - 1 or np.ptp(np.unwrap(yaw[rest:end + 1])) > 1e-9:  # the end of the track, or a turn
        return None
    a, b = window(xy, rest, reach)
    if not (a < rest < b):
        return None
    got = retimed(xy, yaw, a, b, dt)
    if got is None:
        return None
    new_xy, new_yaw = got
    lo = max(a - 2, 0)
    before = largest_wheel_step(xy[lo:b + 3], yaw[lo:b + 3], dt, robot)
    n = len(new_xy) - (len(xy) - (b - a))  # the window's intervals now (b - a before)
    after = largest_wheel_step(new_xy[lo:a + n + 3], new_yaw[lo:a + n + 3], dt, robot)
    if after > STEP_SLACK * max_step + 1e-9 and after > before + 1e-9:  # a corner too sharp to take at speed
        return None
    return (new_xy, new_yaw, a) if accept(new_xy, new_yaw) else None
