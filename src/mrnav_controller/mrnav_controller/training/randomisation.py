"""Domain randomisation of the training rollouts: every path gets its own robot disturbances.

Pure numpy, no ROS. The disturbances are those of the simulator
(:mod:`mrnav_sim.sim.disturbances`): for a share ``fraction`` of the paths, each
parameter is drawn uniformly from the range below (per path, seeded); the
other paths keep the ideal robot (with the dataset's wheel noise only), so
the network still learns the clean case exactly.

=========================  ===================================================  ====================
setting                    drawn per disturbed path                              unit
=========================  ===================================================  ====================
time_constant_s            actuator lag tau, uniform in [lo, hi]                 s
accel_limit_mps2           wheel acceleration limit, uniform in [lo, hi], on a   m/s^2
                           share ``accel_limit_fraction`` of the paths
wheel_noise                multiplicative wheel noise sigma, uniform [lo, hi]    fraction
slip_bias                  constant bias per wheel, uniform in [-b, b]           fraction
latency_steps_max          command latency, integer uniform in 0..max            steps
drop_probability_max       command drop probability, uniform in [0, max]         probability
odom_noise_position_m      odometry white noise sigma, uniform in [0, max]       m
odom_noise_yaw_rad         odometry white noise sigma, uniform in [0, max]       rad
=========================  ===================================================  ====================

With ``predictor: true`` the disturbed paths are driven (and labelled) through
the actuator predictor (:mod:`mrnav_controller.control.predictor`) with each
path's own lag and latency, as the controller runs on a robot whose actuator
model it is given: the network then learns the law of an ideal robot seen
where the robot will be, and the residual of slip, noise and drops.

Odometry *drift* is not randomised: the controller never sees it (it only
sees the estimate), so it cannot learn anything from it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrnav_sim.sim.disturbances import Actuators, Odometry


@dataclass(frozen=True)
class RandomisationConfig:
    """Ranges of the domain randomisation (see the module docstring); ``fraction: 0`` disables it."""

    fraction: float = 0.0
    time_constant_s: tuple[float, float] = (0.0, 0.15)
    accel_limit_mps2: tuple[float, float] = (1.0, 4.0)
    accel_limit_fraction: float = 0.3
    wheel_noise: tuple[float, float] = (0.0, 0.07)
    slip_bias: float = 0.03
    latency_steps_max: int = 2
    drop_probability_max: float = 0.03
    odom_noise_position_m: float = 0.003
    odom_noise_yaw_rad: float = 0.003
    predictor: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.fraction <= 1.0:
            raise ValueError(f"randomisation.fraction must be in [0, 1], got {self.fraction!r}")
        for name in ("time_constant_s", "accel_limit_mps2", "wheel_noise"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi:
                raise ValueError(f"randomisation.{name} must be [lo, hi] with 0 <= lo <= hi, got {[lo, hi]}")
        if not (isinstance(self.latency_steps_max, int) and self.latency_steps_max >= 0):
            raise ValueError(f"randomisation.latency_steps_max must be an integer >= 0, got {self.latency_steps_max!r}")

    @property
    def enabled(self) -> bool:
        return self.fraction > 0.0


def sample_robots(cfg: RandomisationConfig, rng: np.random.Generator, n: int, dt: float,
                  base_noise: np.ndarray) -> tuple[Actuators, Odometry, np.ndarray]:
    """Disturbed actuators and odometry for ``n`` paths, and which paths are disturbed (N,) bool.

    ``base_noise`` (N,) is the dataset's wheel noise of every path (kept on the clean paths).
    """
    disturbed = rng.random(n) < cfg.fraction

    def uniform(lo: float, hi: float) -> np.ndarray:
        return np.where(disturbed, rng.uniform(lo, hi, n), 0.0)

    tau = uniform(*cfg.time_constant_s)
    accel = np.where(rng.random(n) < cfg.accel_limit_fraction, uniform(*cfg.accel_limit_mps2), 0.0)
    noise = np.where(disturbed, rng.uniform(*cfg.wheel_noise, n), base_noise)
    bias = np.where(disturbed[:, None], rng.uniform(-cfg.slip_bias, cfg.slip_bias, (n, 2)), 0.0)
    latency = np.where(disturbed, rng.integers(0, cfg.latency_steps_max + 1, n), 0)
    drop = uniform(0.0, cfg.drop_probability_max)
    odom_xy = uniform(0.0, cfg.odom_noise_position_m)
    odom_yaw = uniform(0.0, cfg.odom_noise_yaw_rad)
    actuators = Actuators(n, dt, tau, accel, noise, bias, latency, drop, rng)
    odometry = Odometry(n, dt, 0.0, 0.0, odom_xy, odom_yaw, 0.0, rng)
    return actuators, odometry, disturbed
