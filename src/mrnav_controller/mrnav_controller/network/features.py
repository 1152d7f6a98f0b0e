"""Tracking errors (paper Eq. 6) and the network's input layouts and normalisation.

Pure numpy, no ROS.

An *input layout* is an ordered tuple of feature names; the model file stores
it, so a model is always fed the features it was trained on. Features (raw,
physical units) and their normalisation scale (the network sees
``raw / scale``, clipped):

==============  =====================================================  =====================
name            meaning                                                 scale
==============  =====================================================  =====================
v_left          measured left wheel rim speed V_L(k) [m/s]              max_wheel_speed
v_right         measured right wheel rim speed V_R(k) [m/s]             max_wheel_speed
ex              along-heading position error, Eq. 6 [m]                 error_scale_m
ey              leftward position error, Eq. 6 [m]                      error_scale_m
eyaw            heading error theta_ref - theta, Eq. 6 [rad]            error_scale_rad
v_left_ref      reference left wheel speed [m/s]: numerical inverse     max_wheel_speed
v_right_ref     kinematics moving reference pose k to pose k+1          max_wheel_speed
==============  =====================================================  =====================

Layouts:

- ``paper``: ``V_L, V_R, ex, ey, e_theta``, the inputs of the paper's Fig. 5.
- ``ik``: the paper's five plus the reference wheel speeds of the next
  reference sample (from :func:`mrnav_sim.model.kinematics.reference_wheel_speeds`).
- ``ik_errors``: the reference wheel speeds and the three errors, without
  the measured wheel speeds.
"""
from __future__ import annotations

import math

import numpy as np

from mrnav_sim.model.kinematics import wrap_angle

FEATURES = ("v_left", "v_right", "ex", "ey", "eyaw", "v_left_ref", "v_right_ref")

LAYOUTS: dict[str, tuple[str, ...]] = {
    "paper": ("v_left", "v_right", "ex", "ey", "eyaw"),
    "ik": ("v_left", "v_right", "ex", "ey", "eyaw", "v_left_ref", "v_right_ref"),
    "ik_errors": ("ex", "ey", "eyaw", "v_left_ref", "v_right_ref"),
}


def layout_columns(layout: str) -> list[int]:
    """Indices of a layout's features in the full feature vector ``FEATURES``."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown input layout {layout!r} (known: {', '.join(LAYOUTS)})")
    return [FEATURES.index(name) for name in LAYOUTS[layout]]


def feature_scales(layout: str, max_wheel_speed: float, error_scale_m: float, error_scale_rad: float) -> np.ndarray:
    """Normalisation scale of each feature of ``layout`` (I,) [physical unit per network unit]."""
    full = {"v_left": max_wheel_speed, "v_right": max_wheel_speed, "ex": error_scale_m, "ey": error_scale_m,
            "eyaw": error_scale_rad, "v_left_ref": max_wheel_speed, "v_right_ref": max_wheel_speed}
    return np.array([full[name] for name in LAYOUTS[layout]], dtype=float)


def robot_frame_errors(pose: np.ndarray, ref_pose: np.ndarray) -> tuple[float, float, float]:
    """Eq. 6: the error ``ref - robot`` rotated into the robot frame.

    Parameters
    ----------
    pose, ref_pose : (3,) arrays [m, m, rad]
        Robot pose and reference pose in the map frame.

    Returns
    -------
    ex : float [m]
        Error along the robot's heading.
    ey : float [m]
        Error to the robot's left.
    eyaw : float [rad]
        ``theta_ref - theta`` wrapped to [-pi, pi).
    """
    dx = float(ref_pose[0]) - float(pose[0])
    dy = float(ref_pose[1]) - float(pose[1])
    c = math.cos(float(pose[2]))
    s = math.sin(float(pose[2]))
    eyaw = (float(ref_pose[2]) - float(pose[2]) + math.pi) % (2.0 * math.pi) - math.pi
    return c * dx + s * dy, -s * dx + c * dy, eyaw


def robot_frame_errors_batch(poses: np.ndarray, ref_poses: np.ndarray) -> np.ndarray:
    """Vectorised :func:`robot_frame_errors`: (N, 3) poses and references -> (N, 3) ``[ex, ey, eyaw]``."""
    d = np.asarray(ref_poses, dtype=float) - np.asarray(poses, dtype=float)
    c = np.cos(poses[:, 2])
    s = np.sin(poses[:, 2])
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], wrap_angle(d[:, 2])])


def full_features(measured: np.ndarray, errors: tuple[float, float, float], ref_speeds: np.ndarray) -> np.ndarray:
    """The full raw feature vector in ``FEATURES`` order (7,).

    Parameters
    ----------
    measured : (2,) array [m/s]
        Measured wheel rim speeds ``V_L(k), V_R(k)`` (zero at rest).
    errors : (ex [m], ey [m], eyaw [rad])
        Eq. 6 errors, see :func:`robot_frame_errors`.
    ref_speeds : (2,) array [m/s]
        Reference wheel speeds moving reference sample k to k+1.
    """
    return np.array([measured[0], measured[1], errors[0], errors[1], errors[2], ref_speeds[0], ref_speeds[1]],
                    dtype=float)
