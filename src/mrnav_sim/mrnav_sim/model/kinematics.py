"""Discrete differential-drive kinematics (paper Eqs. 1 to 3) and their inverse.

Pure numpy, no ROS. Every function is vectorised over N robots.

Model
-----
With wheel rim speeds ``v_l``, ``v_r`` [m/s], wheel base ``l`` [m] and sample
time ``T`` [s], one step from sample j-1 to j is::

    theta(j) = theta(j-1) + (v_r - v_l) / l * T                    (Eq. 3, REP 103)
    x(j)     = x(j-1) + (v_l + v_r) / 2 * cos(theta(j)) * T        (Eq. 1)
    y(j)     = y(j-1) + (v_l + v_r) / 2 * sin(theta(j)) * T        (Eq. 2)

Eqs. 1 and 2 use the *updated* heading theta(j), exactly as the paper writes
them, so one step is a straight chord of length ``v T`` at the new heading.

Heading convention (difference from the paper)
----------------------------------------------
The paper's Eq. 3 reads ``theta(j) = (V_left - V_right) T / l + theta(j-1)``:
a faster right wheel *decreases* theta, i.e. the paper measures theta
clockwise. mrnav follows ROS REP 103 (x forward, y left, z up, yaw
counter-clockwise positive), so a faster right wheel turns the robot left and
*increases* theta. The two conventions are mirror images of each other:
mirroring the world (y -> -y, theta -> -theta) maps a trajectory of one onto
the trajectory of the other with the same wheel speeds (see
``tests/test_kinematics.py``).

Saturation
----------
Wheel rim speeds beyond ``max_wheel_speed`` are saturated by scaling *both*
wheels of that robot by the same factor, which keeps the commanded curvature
(the ratio of angular to linear speed) and only slows the robot down.

Units: metres, seconds, radians, m/s. Shapes: ``state`` (N, 3) rows
``[x, y, theta]``; ``wheel_speeds`` (N, 2) rows ``[v_left, v_right]``.
A single robot may be given as (3,) / (2,) arrays; the result then has the
same one-dimensional shape.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of one differential-drive robot.

    Attributes
    ----------
    wheel_base : float
        Distance l between the two wheels [m] (paper: 0.2 m).
    wheel_radius : float
        Wheel radius [m] (paper: 0.075 m). The model works on rim speeds, so
        the radius only converts rim speed to wheel angular speed.
    max_wheel_speed : float
        Limit on the magnitude of each wheel rim speed [m/s] (paper: 1 m/s).
    radius : float
        Radius of the circular footprint used for collision checks [m].
    """

    wheel_base: float = 0.2
    wheel_radius: float = 0.075
    max_wheel_speed: float = 1.0
    radius: float = 0.15

    def __post_init__(self) -> None:
        for name in ("wheel_base", "wheel_radius", "max_wheel_speed", "radius"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ValueError(f"RobotParams.{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"RobotParams.{name} must be finite and > 0, got {value!r}")


def _as_batch(array: np.ndarray, width: int, what: str) -> tuple[np.ndarray, bool]:
    """Return ``array`` as a float (N, width) array and whether it was 1-D."""
    arr = np.asarray(array, dtype=float)
    single = arr.ndim == 1
    if single:
        arr = arr[np.newaxis, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{what} must have shape (N, {width}) or ({width},), got {np.shape(array)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} contains NaN or infinite values: {arr[~np.all(np.isfinite(arr), axis=1)]}")
    return arr, single


def _check_dt(dt: float) -> float:
    if not isinstance(dt, (int, float, np.floating)) or isinstance(dt, bool):
        raise ValueError(f"dt must be a number of seconds, got {dt!r}")
    if not math.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
    return float(dt)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles [rad] to the interval [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def saturate(wheel_speeds: np.ndarray, max_wheel_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Limit wheel rim speeds to ``max_wheel_speed`` keeping each robot's curvature.

    Parameters
    ----------
    wheel_speeds : (N, 2) or (2,) array [m/s]
        Requested ``[v_left, v_right]``.
    max_wheel_speed : float
        Limit on ``|v_left|`` and ``|v_right|`` [m/s].

    Returns
    -------
    limited : array, same shape as ``wheel_speeds`` [m/s]
    saturated : (N,) or () bool array
        True where the request exceeded the limit and was scaled down.
    """
    speeds, single = _as_batch(wheel_speeds, 2, "wheel_speeds")
    peak = np.max(np.abs(speeds), axis=1)
    saturated = peak > max_wheel_speed
    scale = np.ones_like(peak)
    scale[saturated] = max_wheel_speed / peak[saturated]
    limited = speeds * scale[:, np.newaxis]
    if single:
        return limited[0], saturated[0]
    return limited, saturated


def body_velocity(wheel_speeds: np.ndarray, params: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """Linear speed v [m/s] and yaw rate omega [rad/s] (REP 103) from wheel rim speeds."""
    speeds = np.asarray(wheel_speeds, dtype=float)
    v = 0.5 * (speeds[..., 0] + speeds[..., 1])
    omega = (speeds[..., 1] - speeds[..., 0]) / params.wheel_base
    return v, omega


def wheel_speeds_from_body(v: np.ndarray, omega: np.ndarray, params: RobotParams) -> np.ndarray:
    """Wheel rim speeds ``[v_left, v_right]`` [m/s] for linear speed v [m/s] and yaw rate omega [rad/s].

    Scalars give a (2,) array, arrays of shape S give shape S + (2,).
    """
    if isinstance(v, float) and isinstance(omega, float):  # one robot, once per control step: no array maths
        half = 0.5 * params.wheel_base * omega
        return np.array([v - half, v + half])
    v = np.asarray(v, dtype=float)
    omega = np.asarray(omega, dtype=float)
    half = 0.5 * params.wheel_base * omega
    return np.stack([v - half, v + half], axis=-1)


def step(state: np.ndarray, wheel_speeds: np.ndarray, dt: float, params: RobotParams) -> np.ndarray:
    """Advance robots one sample with Eqs. 1 to 3 (REP 103 heading).

    Wheel speeds above ``params.max_wheel_speed`` are saturated first (see
    :func:`saturate`; call it yourself to count saturations).

    Parameters
    ----------
    state : (N, 3) or (3,) array [m, m, rad]
        Poses ``[x, y, theta]`` at sample j-1.
    wheel_speeds : (N, 2) or (2,) array [m/s]
        Wheel rim speeds ``[v_left, v_right]`` held during the sample.
    dt : float
        Sample time T [s], > 0.
    params : RobotParams

    Returns
    -------
    (N, 3) or (3,) array [m, m, rad]
        Poses at sample j, heading wrapped to [-pi, pi).

    Raises
    ------
    ValueError
        For NaN or infinite inputs, mismatched shapes, or ``dt <= 0``.
    """
    dt = _check_dt(dt)
    poses, single = _as_batch(state, 3, "state")
    speeds, single_w = _as_batch(wheel_speeds, 2, "wheel_speeds")
    if speeds.shape[0] != poses.shape[0]:
        raise ValueError(f"state has {poses.shape[0]} robots but wheel_speeds has {speeds.shape[0]}")
    speeds, _ = saturate(speeds, params.max_wheel_speed)
    v, omega = body_velocity(speeds, params)
    theta = poses[:, 2] + omega * dt
    out = np.empty_like(poses)
    out[:, 0] = poses[:, 0] + v * np.cos(theta) * dt
    out[:, 1] = poses[:, 1] + v * np.sin(theta) * dt
    out[:, 2] = wrap_angle(theta)
    return out[0] if single and single_w else out


def inverse(state: np.ndarray, next_state: np.ndarray, dt: float, params: RobotParams) -> np.ndarray:
    """Numerical inverse kinematics: wheel speeds that move ``state`` to ``next_state`` in one step.

    The yaw rate comes from the heading change (Eq. 3 solved for the wheel
    difference); the linear speed from the displacement projected on the
    *new* heading (Eqs. 1 and 2 solved for the wheel sum). When
    ``next_state`` is reachable in one step (its displacement lies along its
    own heading), :func:`step` of the result reproduces it exactly. The
    result is *not* saturated: compare it against ``params.max_wheel_speed``
    to see whether the reference is feasible.

    Parameters
    ----------
    state, next_state : (N, 3) or (3,) arrays [m, m, rad]
    dt : float
        Sample time [s], > 0.
    params : RobotParams

    Returns
    -------
    (N, 2) or (2,) array [m/s]
        ``[v_left, v_right]``.
    """
    dt = _check_dt(dt)
    poses, single = _as_batch(state, 3, "state")
    nxt, _ = _as_batch(next_state, 3, "next_state")
    if nxt.shape != poses.shape:
        raise ValueError(f"state and next_state shapes differ: {poses.shape} vs {nxt.shape}")
    dtheta = wrap_angle(nxt[:, 2] - poses[:, 2])
    omega = dtheta / dt
    heading = poses[:, 2] + dtheta
    v = ((nxt[:, 0] - poses[:, 0]) * np.cos(heading) + (nxt[:, 1] - poses[:, 1]) * np.sin(heading)) / dt
    speeds = wheel_speeds_from_body(v, omega, params)
    return speeds[0] if single else speeds


def reference_wheel_speeds(xy: np.ndarray, dt: float, params: RobotParams,
                           initial_yaw: float | None = None,
                           turn_yaw: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Headings and wheel speeds that make the model pass exactly through ``xy``.

    The heading of sample k (k >= 1) is the direction of the chord from
    sample k-1 to k, which is the heading Eqs. 1 and 2 need to land on sample
    k; sample 0 takes ``initial_yaw`` or, if None, the heading of the first
    chord (of a reference that never moves: ``turn_yaw[0]``, else 0). Where two samples coincide (robot at rest) the previous heading is
    kept, unless ``turn_yaw`` is given and changes between the two samples:
    then sample k takes ``turn_yaw[k]`` (a turn in place: zero speed, turn
    rate ``wrap(turn_yaw[k] - heading[k-1]) / dt``, wheels ``-+ omega l / 2``).

    Parameters
    ----------
    xy : (K, 2) array [m]
        Reference positions sampled every ``dt``.
    dt : float
        Sample time [s].
    params : RobotParams
    initial_yaw : float [rad], optional
    turn_yaw : (K,) array [rad], optional
        The reference's own headings (e.g. a plan's orientations), used only
        for the turns in place described above.

    Returns
    -------
    poses : (K, 3) array [m, m, rad]
        Reference poses with chord headings (and the turns in place).
    wheel_speeds : (K-1, 2) array [m/s]
        Row k moves pose k to pose k+1 (unsaturated).
    """
    dt = _check_dt(dt)
    pts = np.asarray(xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ValueError(f"xy must have shape (K >= 2, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("xy contains NaN or infinite values")
    d = np.diff(pts, axis=0)
    dist = np.hypot(d[:, 0], d[:, 1])
    chord = np.arctan2(d[:, 1], d[:, 0])
    moving = dist > 1e-12
    yaw = np.empty(pts.shape[0])
    turns = np.zeros(pts.shape[0] - 1, dtype=bool)
    if turn_yaw is not None:
        turn_yaw = np.asarray(turn_yaw, dtype=float).reshape(-1)
        if turn_yaw.shape[0] != pts.shape[0] or not np.all(np.isfinite(turn_yaw)):
            raise ValueError(f"turn_yaw must be {pts.shape[0]} finite headings, got shape {turn_yaw.shape}")
        turns = ~moving & (np.abs(wrap_angle(np.diff(turn_yaw))) > 1e-9)  # turn_errors.TURN_EPS
    if initial_yaw is not None:
        yaw[0] = initial_yaw
    elif np.any(moving):
        yaw[0] = chord[np.argmax(moving)]
    else:  # a reference that never moves (a robot held where it stands) keeps its own heading, not 0
        yaw[0] = turn_yaw[0] if turn_yaw is not None else 0.0
    if not turns.any():  # each sample keeps the chord of the last move before it (yaw[0] before any)
        last = np.maximum.accumulate(np.where(moving, np.arange(1, pts.shape[0]), 0))
        yaw[1:] = np.where(last > 0, chord[np.maximum(last - 1, 0)], yaw[0])
    else:
        for k in range(1, pts.shape[0]):
            if moving[k - 1]:
                yaw[k] = chord[k - 1]
            elif turns[k - 1]:
                yaw[k] = yaw[k - 1] + wrap_angle(turn_yaw[k] - yaw[k - 1])
            else:
                yaw[k] = yaw[k - 1]
    # Unwrap so that heading differences are the short way round.
    yaw = np.unwrap(yaw)
    poses = np.column_stack([pts, yaw])
    speeds = inverse(poses[:-1], poses[1:], dt, params)
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses, speeds
