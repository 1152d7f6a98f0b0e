"""Classical controllers for comparison with the MERNN: Kanayama's tracking law and open-loop feedforward.

Pure numpy, no ROS. Both use the same inputs as the network: the Eq. 6 errors
and the reference wheel speeds from numerical inverse kinematics.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, body_velocity, saturate, wheel_speeds_from_body


@dataclass(frozen=True)
class KanayamaGains:
    """Gains of Kanayama's law (Kanayama et al. 1990, the common form with a speed-independent heading term).

    Attributes
    ----------
    kx : float
        Along-track gain [1/s].
    ky : float
        Lateral gain [1/m^2] (multiplied by the reference speed).
    ktheta : float
        Heading gain [1/s].
    """

    kx: float = 3.0
    ky: float = 100.0
    ktheta: float = 4.0


def kanayama_wheel_speeds(errors: np.ndarray, ref_speeds: np.ndarray, params: RobotParams,
                          gains: KanayamaGains = KanayamaGains()) -> tuple[np.ndarray, bool]:
    """Kanayama's law with feedforward, saturated.

    ``v = v_r cos(e_theta) + kx ex``,
    ``w = w_r + ky v_r ey + ktheta sin(e_theta)``,
    with ``(v_r, w_r)`` the body velocity of the reference wheel speeds.

    Parameters
    ----------
    errors : (3,) array
        Eq. 6 errors ``[ex [m], ey [m], e_theta [rad]]``.
    ref_speeds : (2,) array [m/s]
    params : RobotParams
    gains : KanayamaGains

    Returns
    -------
    wheel_speeds : (2,) array [m/s]
    saturated : bool
        Whether the request exceeded the wheel-speed limit.
    """
    ex, ey, eth = float(errors[0]), float(errors[1]), float(errors[2])
    v_r, w_r = body_velocity(np.asarray(ref_speeds, dtype=float), params)
    v = v_r * np.cos(eth) + gains.kx * ex
    w = w_r + gains.ky * v_r * ey + gains.ktheta * np.sin(eth)
    speeds, sat = saturate(wheel_speeds_from_body(v, w, params), params.max_wheel_speed)
    return speeds, bool(sat)


def feedforward_wheel_speeds(ref_speeds: np.ndarray, params: RobotParams) -> tuple[np.ndarray, bool]:
    """Open loop: the reference wheel speeds of numerical inverse kinematics, saturated."""
    speeds, sat = saturate(np.asarray(ref_speeds, dtype=float), params.max_wheel_speed)
    return speeds, bool(sat)
