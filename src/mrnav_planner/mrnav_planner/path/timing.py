"""Time a curve: samples every T at the nominal speed, with gentle (raised-cosine) start and stop.

The speed along the curve rises from 0 to ``V`` as ``V (1 - cos(pi t / t_r)) / 2``
over the ramp time ``t_r`` (zero acceleration at both ends of the ramp), stays
at ``V`` and falls back symmetrically. If the curve is shorter than ``V t_r``
the peak speed is lowered so that the two ramps meet. The whole profile is
slowed very slightly so that it lasts an integer number of samples: sample 0
is the start, the last sample is exactly the goal. Heading is the curve's
tangent. Wheel speeds are checked with
:func:`mrnav_sim.model.kinematics.reference_wheel_speeds` (the speeds that make the
Eqs. 1-3 model pass exactly through the samples); where they exceed the
limit, the curve is driven slower there (or, where that does not suffice, the
whole speed is lowered and the curve retimed). Optionally tight turns are then
driven slower, where the wheel speeds would change too fast from one sample to the
next (:mod:`.corner_speed`).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds

from mrnav_planner.path.corner_speed import slow_corners, within_wheel_limit
from mrnav_planner.path.smoothing import Curve


@dataclass(frozen=True)
class Timed:
    """Samples k = 0..K every ``T``: ``s`` arc length [m], ``xy`` (K+1, 2) [m], ``yaw`` [rad], peak speed [m/s].

    ``speed_cap``: where tight turns are driven slower (:mod:`.corner_speed`), the speed cap the timing keeps,
    (arc lengths (G,) [m] along the curve, speeds (G,) [m/s]); None when the nominal ``speed`` is the only one.
    """

    s: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    speed: float
    peak_wheel_speed: float
    speed_cap: Optional[tuple] = None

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
               attempts: int = 6, max_wheel_step: float = 0.0) -> Timed:
    """Sample ``curve`` every ``dt`` [s] at ``speed`` [m/s], keeping the wheels within their speed limit.

    Where a wheel would run faster than ``robot.max_wheel_speed`` (the outer wheel of a curve driven fast), the
    curve is first driven slower there alone (:func:`.corner_speed.within_wheel_limit`: the straights keep
    ``speed``); where that does not suffice, the whole path is driven slower (``speed`` times 0.6, up to
    ``attempts`` times). With ``max_wheel_step`` [m/s] > 0, tight turns are then driven slower where a wheel speed
    would change by more than that from one sample to the next (:func:`.corner_speed.slow_corners`, slowing down
    and speeding up no harder than the ramps, ``pi v / (2 ramp_time)``); the rest of the timing stays as it was.

    Raises
    ------
    TimingError
        When even the slowest attempt needs wheel speeds above ``robot.max_wheel_speed``.
    """
    v = speed
    peak = math.inf
    for attempt in range(attempts):
        s = arc_length_profile(curve.length, dt, v, ramp_time)
        xy = curve.position(s)
        yaw = curve.heading(s)
        _, wheels = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]))
        peak = float(np.max(np.abs(wheels))) if len(wheels) else 0.0
        cap = None
        if peak > robot.max_wheel_speed and attempt == 0:  # too fast on some curve: slower there alone
            got = within_wheel_limit(curve, s, dt, robot, math.pi * v / (2.0 * ramp_time), float(yaw[0]))
            if got is not None:
                s, cap = got
                xy, yaw = curve.position(s), curve.heading(s)
                _, wheels = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]))
                peak = float(np.max(np.abs(wheels)))
        if peak <= robot.max_wheel_speed:
            if max_wheel_step > 0:
                slowed, _, got = slow_corners(curve, s, dt, robot, max_wheel_step, math.pi * v / (2.0 * ramp_time),
                                              float(yaw[0]))
                if got is not None:
                    xy2, yaw2 = curve.position(slowed), curve.heading(slowed)
                    _, wheels = reference_wheel_speeds(xy2, dt, robot, initial_yaw=float(yaw2[0]))
                    peak2 = float(np.max(np.abs(wheels)))
                    if peak2 <= robot.max_wheel_speed:  # (slower: always, but checked)
                        s, xy, yaw, peak = slowed, xy2, yaw2, peak2
                        cap = got if cap is None else (got[0], np.minimum(got[1], cap[1]))  # (the same grid)
            yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
            return Timed(s=s, xy=xy, yaw=yaw, speed=v, peak_wheel_speed=peak, speed_cap=cap)
        v *= 0.6
    raise TimingError(f"wheel speeds reach {peak:.2f} m/s > limit {robot.max_wheel_speed:g} m/s even at "
                      f"{v / 0.6:.3f} m/s along the path")


def wheel_figures(xy: np.ndarray, yaw: np.ndarray, dt: float, robot: RobotParams) -> tuple[float, float]:
    """(largest wheel rim speed [m/s], largest change of one from a sample to the next [m/s]) of the reference
    ``xy`` (K, 2) [m], ``yaw`` (K,) [rad] every ``dt`` [s] (the wheel speeds that make the model pass through it),
    the robot at rest before and after it."""
    _, wheels = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]), turn_yaw=yaw)
    if not len(wheels):
        return 0.0, 0.0
    rest = np.zeros((1, 2))
    return float(np.max(np.abs(wheels))), float(np.max(np.abs(np.diff(np.vstack([rest, wheels, rest]), axis=0))))
