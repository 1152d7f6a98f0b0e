"""Slow a timed reference down where a tight turn would change its wheel speeds too fast.

At the nominal speed a differential-drive robot on a curve runs its wheels at ``v (1 -+ kappa l / 2)``
(``l`` the wheel base): where the curvature ``kappa`` changes quickly (a detour's via point, a hairpin
of the smoothing) the wheel speeds change by about ``l / 2 v^2 dkappa/ds T`` from one sample to the
next, far more than the robot's wheels can follow (0.27 m/s in one 0.1 s sample at a detour's corner,
2.7 m/s^2). The step falls with the square of the speed, so the cure is to drive the corner slower.

:func:`slow_corners` takes a timed reference (arc lengths ``s_k`` every ``T``), measures the wheel
speeds that make the Eqs. 1-3 model pass through its samples, and lowers a speed cap ``v_cap(s)``
around every sample where one of them changes by more than ``max_step``, by the square root of the
excess, then retimes: the new speed is ``min(v_old(s), v_fb(s))``, where ``v_fb`` is the cap made
reachable at constant acceleration ``a`` (``v_fb(s)^2 = min_j v_cap(s_j)^2 + 2 a |s - s_j|``, the
forward-backward pass in closed form), so the start and stop ramps and every stretch the cap does
not touch keep their old timing. Repeated until no step exceeds ``max_step`` or the cap stops
helping (a polyline's vertex turns in one sample at any speed); the timing with the smallest peak
step is returned.

Plain numpy: no ROS. Lengths in metres, speeds in m/s, times in samples of ``T`` seconds.
"""
from __future__ import annotations

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds

from mrnav_planner.path.smoothing import Curve

GRID = 0.005  # [m] spacing of the speed cap's grid along the curve
PAD = 0.02  # [m] a cap covers the stretch of the samples around a large step and this much more
ROUNDS = 12  # retimings at most
FLOOR = 0.1  # the cap never goes below this fraction of the nominal speed


def wheel_steps(xy: np.ndarray, dt: float, robot: RobotParams, initial_yaw: float) -> np.ndarray:
    """Largest change of a wheel speed (K-1,) [m/s] at the interior samples 1..K-1 of ``xy`` (K, 2) [m] (between the
    wheel speeds that move sample k-1 to k and those that move k to k+1)."""
    _, wheels = reference_wheel_speeds(xy, dt, robot, initial_yaw=initial_yaw)
    if len(wheels) < 2:
        return np.zeros(max(len(xy) - 2, 0))
    return np.abs(np.diff(wheels, axis=0)).max(axis=1)


def reachable_cap(s: np.ndarray, cap: np.ndarray, acceleration: float) -> np.ndarray:
    """The largest speeds (G,) [m/s] at the grid points ``s`` (G,) [m] within ``cap`` (G,) [m/s] that change at no more
    than ``acceleration`` [m/s^2]: ``v(s)^2 = min_j cap_j^2 + 2 a |s - s_j|`` (the forward and backward passes)."""
    c2 = cap * cap
    two_a = 2.0 * acceleration
    forward = two_a * s + np.minimum.accumulate(c2 - two_a * s)
    backward = -two_a * s + np.minimum.accumulate((c2 + two_a * s)[::-1])[::-1]
    return np.sqrt(np.maximum(np.minimum(forward, backward), 0.0))


def retime(s_k: np.ndarray, dt: float, grid: np.ndarray, cap: np.ndarray, acceleration: float) -> np.ndarray:
    """Arc lengths (K'+1,) [m] every ``dt`` [s] of the timing ``s_k`` (K+1,) [m] slowed to the speed cap ``cap`` on
    ``grid`` [m/s, m] (reachable at ``acceleration`` [m/s^2]): where the old speed is below the cap the old timing
    is kept, and the whole is stretched very slightly to last an integer number of samples.

    The arc is cut at the grid points and the old samples; a piece the cap slows is driven at constant
    acceleration between the speeds ``min(v_old, v_cap)`` at its two ends (``v_cap^2`` linear in s between grid
    points, so no piece changes speed harder than ``acceleration``), an untouched piece at its old, constant
    speed. (A constant speed per piece would step the speed at every piece's end: at a few cm/s a 5 mm piece
    lasts several samples, and each step of the ramp lands in one sample, up to twice the limit at T = 0.02 s.)
    """
    v_fb = reachable_cap(grid, cap, acceleration)
    pts = np.union1d(grid, s_k)
    ds = np.diff(pts)
    t_old = np.interp(pts, s_k, np.arange(len(s_k)) * dt)
    mid = 0.5 * (pts[1:] + pts[:-1])
    # the old speed on each piece: constant between two samples
    j = np.clip(np.searchsorted(s_k, mid, side="right") - 1, 0, len(s_k) - 2)
    v_old = (s_k[j + 1] - s_k[j]) / dt
    v_cap = np.sqrt(np.interp(pts, grid, v_fb * v_fb))
    u0 = np.minimum(v_cap[:-1], v_old)
    u1 = np.minimum(v_cap[1:], v_old)
    slower = (u0 < v_old) | (u1 < v_old)
    u0 = np.where(slower, u0, v_old)
    u1 = np.where(slower, u1, v_old)
    span = np.diff(t_old)
    extra = np.zeros(len(ds))
    extra[slower] = 2.0 * ds[slower] / (u0[slower] + u1[slower]) - span[slower]
    t_new = t_old + np.concatenate([[0.0], np.cumsum(extra)])
    span = span + extra
    total = float(t_new[-1])
    k = max(int(np.ceil(total / dt - 1e-9)), 2)
    at = np.arange(k + 1) * (total / k)
    out = np.interp(at, t_new, pts)  # exact on the untouched pieces (constant speed)
    i = np.clip(np.searchsorted(t_new, at, side="right") - 1, 0, len(ds) - 1)
    ramp = slower[i] & (span[i] > 0)
    i = i[ramp]
    tau = np.clip(at[ramp] - t_new[i], 0.0, span[i])
    rate = (u1[i] - u0[i]) / span[i]
    out[ramp] = np.minimum(pts[i] + u0[i] * tau + 0.5 * rate * tau * tau, pts[i + 1])
    out = np.maximum.accumulate(out)
    out[0], out[-1] = 0.0, s_k[-1]
    return out


def _lower(cap: np.ndarray, grid: np.ndarray, start: np.ndarray, end: np.ndarray, target: np.ndarray) -> bool:
    """Lower the speed cap ``cap`` (G,) [m/s] on ``grid`` (G,) [m], in place, to ``target[j]`` [m/s] over each stretch
    ``start[j] - PAD`` .. ``end[j] + PAD`` [m]; True when some of it was above its target (the cap went down)."""
    lo = np.searchsorted(grid, start - PAD)
    hi = np.searchsorted(grid, end + PAD, side="right")
    lowered = False
    for a, b, v in zip(lo, hi, target):
        piece = cap[a:b]  # (a view: lowered in place)
        if np.any(piece > v + 1e-12):
            np.minimum(piece, v, out=piece)
            lowered = True
    return lowered


def slow_corners(curve: Curve, s_k: np.ndarray, dt: float, robot: RobotParams, max_step: float,
                 acceleration: float, initial_yaw: float) -> tuple[np.ndarray, float, "tuple | None"]:
    """The timing ``s_k`` (K+1,) [m] of ``curve`` slowed where a wheel speed would change by more than ``max_step``
    [m/s] from one sample to the next (see the module docstring), its largest such change [m/s] and the speed
    cap it keeps: (grid (G,) [m] of arc lengths along ``curve``, speeds (G,) [m/s]), None when not slowed.

    ``acceleration`` [m/s^2] bounds the speed changes of the slow-downs; ``initial_yaw`` [rad] is the heading at
    sample 0. Returns ``s_k`` itself when no step exceeds ``max_step``.
    """
    def peak(s):
        steps = wheel_steps(curve.position(s), dt, robot, initial_yaw)
        return steps, float(steps.max()) if len(steps) else 0.0

    steps, worst = peak(s_k)
    if worst <= max_step or curve.length <= 0:
        return s_k, worst, None
    nominal = float(np.max(np.diff(s_k))) / dt
    grid = np.linspace(0.0, curve.length, max(int(np.ceil(curve.length / GRID)) + 1, 2))
    cap = np.full(len(grid), np.inf)
    best, best_peak, best_cap, s = s_k, worst, None, s_k
    for _ in range(ROUNDS):
        over = np.flatnonzero(steps > max_step) + 1  # interior samples (steps[j] is at sample j + 1)
        if not len(over):
            break
        speed = (s[over + 1] - s[over - 1]) / (2.0 * dt)
        factor = np.clip(0.95 * np.sqrt(max_step / steps[over - 1]), 0.3, 0.95)
        target = np.maximum(speed * factor, FLOOR * nominal)
        if not _lower(cap, grid, s[over - 1], s[over + 1], target):  # at its floor there: slower does not help
            break
        s = retime(s_k, dt, grid, np.minimum(cap, nominal), acceleration)
        steps, got = peak(s)
        if got < best_peak:
            best, best_peak, best_cap = s, got, (grid, reachable_cap(grid, np.minimum(cap, nominal), acceleration))
        if got <= max_step:
            break
    return best, best_peak, best_cap


def within_wheel_limit(curve: Curve, s_k: np.ndarray, dt: float, robot: RobotParams, acceleration: float,
                       initial_yaw: float, margin: float = 0.98) -> "tuple | None":
    """The timing ``s_k`` (K+1,) [m] of ``curve`` slowed only where a wheel would run faster than
    ``robot.max_wheel_speed`` (the outer wheel of a curve, ``v (1 + |kappa| l / 2)``): (arc lengths (K'+1,) [m]
    every ``dt``, the speed cap it keeps (grid (G,) [m], speeds (G,) [m/s])), or None where capping does not bring
    every wheel within the limit (then the whole path must be driven slower).

    Where a step's wheel runs at ``w`` > the limit ``W``, the cap around it becomes ``margin W / w`` of that step's
    speed; the cap is reached at ``acceleration`` [m/s^2] (:func:`reachable_cap`), so the straights keep the
    nominal speed and the start and stop ramps their timing. ``initial_yaw`` [rad] is the heading at sample 0.
    """
    limit = robot.max_wheel_speed
    if curve.length <= 0 or len(s_k) < 3:
        return None
    nominal = float(np.max(np.diff(s_k))) / dt
    grid = np.linspace(0.0, curve.length, max(int(np.ceil(curve.length / GRID)) + 1, 2))
    cap = np.full(len(grid), nominal)
    s = s_k
    for _ in range(ROUNDS):
        _, wheels = reference_wheel_speeds(curve.position(s), dt, robot, initial_yaw=initial_yaw)
        fastest = np.abs(wheels).max(axis=1)  # step k moves sample k to k + 1
        over = np.flatnonzero(fastest > limit)
        if not len(over):
            return s, (grid, reachable_cap(grid, cap, acceleration))
        speed = (s[over + 1] - s[over]) / dt
        target = np.maximum(speed * margin * limit / fastest[over], FLOOR * nominal)
        if not _lower(cap, grid, s[over], s[over + 1], target):  # at its floor there: slower here does not help
            return None
        s = retime(s_k, dt, grid, cap, acceleration)
    return None
