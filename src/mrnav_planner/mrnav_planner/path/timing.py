"""Time a curve: samples every T at the nominal speed, with gentle (raised-cosine) start and stop.

The speed along the curve rises from 0 to ``V`` as ``V (1 - cos(pi t / t_r)) / 2``
over the ramp time ``t_r`` (zero acceleration at both ends of the ramp), stays
at ``V`` and falls back symmetrically. If the curve is shorter than ``V t_r``
the peak speed is lowered so that the two ramps meet. The whole profile is
slowed very slightly so that it lasts an integer number of samples: sample 0
is the start, the last sample is exactly the goal. Heading is the curve's
tangent. Wheel speeds are checked with
:func:`mrnav_sim.model.kinematics.reference_wheel_speeds` (the speeds that make the
Eqs. 1-3 model pass exactly through the samples); when they exceed the
limit, the speed is lowered and the curve retimed.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds

from mrnav_planner.path.smoothing import Curve


@dataclass(frozen=True)
class Timed:
    """Samples k = 0..K every ``T``: ``s`` arc length [m], ``xy`` (K+1, 2) [m], ``yaw`` [rad], peak speed [m/s]."""

    s: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    speed: float
    peak_wheel_speed: float

    @property
    def duration(self) -> float:
        return float(len(self.s) - 1)


class TimingError(ValueError):
    """No speed keeps the wheel speeds within the limit on this curve."""


def arc_length_profile(length: float, dt: float, speed: float, ramp_time: float) -> np.ndarray:
    """Arc lengths s_k [m] at t = k dt, k = 0..K, from 0 to ``length`` exactly (raised-cosine ramps)."""
    if length <= 0:
        return np.array([0.0, 0.0])
    v = speed
    tr = ramp_time
    if length < v * tr:
        v = length / tr
    duration = 2.0 * tr + (length - v * tr) / v
    k = max(int(math.ceil(duration / dt - 1e-9)), 2)
    t = np.arange(k + 1) * (duration / k)

    def ramp(tt):
        return v * (0.5 * tt - tr / (2.0 * math.pi) * np.sin(math.pi * tt / tr))

    s = np.where(t < tr, ramp(np.minimum(t, tr)), v * tr / 2.0 + v * (t - tr))
    tail = t > duration - tr
    s = np.where(tail, length - ramp(np.clip(duration - t, 0.0, tr)), s)
    s[0], s[-1] = 0.0, length
    return np.clip(s, 0.0, length)


def time_curve(curve: Curve, dt: float, speed: float, robot: RobotParams, ramp_time: float = 1.0,
               attempts: int = 6) -> Timed:
    """Sample ``curve`` every ``dt`` [s] at ``speed`` [m/s], lowering the speed until wheels are within limits.

    Raises
    ------
    TimingError
        When even the slowest attempt needs wheel speeds above ``robot.max_wheel_speed``.
    """
    v = speed
    peak = math.inf
    for _ in range(attempts):
        s = arc_length_profile(curve.length, dt, v, ramp_time)
        xy = curve.position(s)
        yaw = curve.heading(s)
        _, wheels = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]))
        peak = float(np.max(np.abs(wheels))) if len(wheels) else 0.0
        if peak <= robot.max_wheel_speed:
            yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
            return Timed(s=s, xy=xy, yaw=yaw, speed=v, peak_wheel_speed=peak)
        v *= 0.6
    raise TimingError(f"wheel speeds reach {peak:.2f} m/s > limit {robot.max_wheel_speed:g} m/s even at "
                      f"{v / 0.6:.3f} m/s along the path")
