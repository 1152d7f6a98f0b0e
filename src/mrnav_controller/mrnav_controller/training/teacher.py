"""The teacher law the MERNN is trained to imitate: inverse-kinematics feedforward plus point-offset feedback.

Pure numpy, no ROS. Vectorised over N robots (one row per training path).

Law
---
Let ``(v_r, w_r)`` be the body velocity of the reference wheel speeds (the
numerical inverse kinematics moving reference pose k to k+1) and
``(ex, ey, e_theta)`` the Eq. 6 errors. A point ``d`` metres ahead of the
wheel axle is fully actuated (its velocity is an invertible function of
``v, w``), so it is driven to the same point ahead of the reference pose with
a first-order error decay of rate ``gain`` [1/s] (feedback linearisation)::

    v = v_r cos(e_theta) - d w_r sin(e_theta) + gain (ex + d (cos(e_theta) - 1))
    w = (v_r sin(e_theta) + d w_r cos(e_theta) + gain (ey + d sin(e_theta))) / d

With zero error this is exactly the feedforward ``(v_r, w_r)``; the position
error of the point decays at ``gain`` whatever the speed, and the heading
follows at rate ``v_r / d`` (forward references). The result is saturated to
the wheel-speed limit keeping the curvature.
"""
from __future__ import annotations

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, body_velocity, saturate, wheel_speeds_from_body


def teacher_wheel_speeds(errors: np.ndarray, ref_speeds: np.ndarray, params: RobotParams, gain: float,
                         lookahead: float) -> np.ndarray:
    """Teacher wheel rim speeds (saturated).

    Parameters
    ----------
    errors : (N, 3) array [m, m, rad]
        Eq. 6 errors ``[ex, ey, e_theta]``.
    ref_speeds : (N, 2) array [m/s]
        Reference wheel speeds ``[v_left_ref, v_right_ref]``.
    params : RobotParams
    gain : float
        Error decay rate of the controlled point [1/s].
    lookahead : float
        Distance d of the controlled point ahead of the axle [m], > 0.

    Returns
    -------
    (N, 2) array [m/s]
    """
    e = np.atleast_2d(np.asarray(errors, dtype=float))
    v_r, w_r = body_velocity(np.atleast_2d(ref_speeds), params)
    c, s = np.cos(e[:, 2]), np.sin(e[:, 2])
    d = lookahead
    v = v_r * c - d * w_r * s + gain * (e[:, 0] + d * (c - 1.0))
    w = (v_r * s + d * w_r * c + gain * (e[:, 1] + d * s)) / d
    speeds, _ = saturate(wheel_speeds_from_body(v, w, params), params.max_wheel_speed)
    return speeds
