"""Actuator predictor: see the robot where it will be when the command being computed acts.

Pure numpy, no ROS. Vectorised over N robots (one row per robot or training path).

Why
---
With ``L`` steps of command latency and a first-order wheel lag of time constant
``tau`` (the simulator's :class:`mrnav_sim.sim.disturbances.Actuators`, steps 2 and 3), the
command sent at sample k moves the wheels only from sample ``k + L`` on, and
only by ``g = 1 - exp(-T / tau)`` of the way per step. A memoryless law on the
Eq. 6 errors at sample k then corrects an error the robot no longer has, late.

What it does (a Smith predictor with a known actuator model)
------------------------------------------------------------
At sample k, given the pose estimate, the measured (encoder) wheel speeds
``w(k)`` and the reference pose and wheel speeds at k:

1. *Robot*: propagate the pose through the ``L`` commands still in flight (sent
   at ``k - L .. k - 1``, applied at ``k .. k + L - 1``) with the lag model
   ``w <- w + g (u - w)`` and Eqs. 1 to 3 moved by the lagged speeds (as the
   simulator does), giving the pose ``P(k + L)`` and wheel speeds ``w(k + L)``.
2. *Reference*: move the reference pose ``L`` steps with the reference wheel
   speeds of sample k (exact for ``L = 1``: those speeds move reference k to
   k + 1; for larger ``L`` the reference is assumed to keep its speeds).
3. The inner law computes the wheel speeds ``v`` an ideal robot should turn at
   from ``P(k + L)`` during step ``k + L`` (:meth:`ActuatorPredictor.predict`).
4. *Lag inversion*: the command is ``u = w(k + L) + (v - w(k + L)) / g`` so that
   the lagged wheels reach ``v`` in that step (:meth:`ActuatorPredictor.invert`),
   saturated keeping the ratio of the wheel speeds.

With ``L = 0`` and ``tau = 0`` every step is the identity, so a predictor on an
ideal robot changes nothing. Slip, noise, drops and the acceleration limit
are not modelled (the controller cannot know them); they stay for the
feedback to correct.
"""
from __future__ import annotations

import math

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, saturate, step


def lag_gain(time_constant: np.ndarray, dt: float) -> np.ndarray:
    """Per-step gain ``g = 1 - exp(-dt / tau)`` of the exact first-order lag (1 where ``tau <= 0``), shape of ``tau``."""
    tau = np.asarray(time_constant, dtype=float)
    lagged = tau > 0
    return np.where(lagged, -np.expm1(-dt / np.where(lagged, tau, 1.0)), 1.0)


class ActuatorPredictor:
    """The in-flight commands and the lag model of N robots (see the module docstring).

    Parameters (scalars for all robots or (N,) arrays)
    ----------
    n : number of robots
    params : RobotParams (wheel base, wheel-speed limit)
    dt : sample time T [s]
    time_constant : actuator lag tau [s]; 0: none
    latency : command latency [steps], integers >= 0
    accel_limit : wheel rim acceleration limit [m/s^2] after the lag, as the simulator applies it; 0: none (a
        known limit makes the prediction exact where the lag inversion asks more than the wheels can do in a step)
    """

    def __init__(self, n: int, params: RobotParams, dt: float, time_constant=0.0, latency=0, accel_limit=0.0) -> None:
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        self.n, self.params, self.dt = n, params, float(dt)
        accel = np.broadcast_to(np.asarray(accel_limit, dtype=float), (n,))
        if np.any(~np.isfinite(accel)) or np.any(accel < 0):
            raise ValueError(f"accel_limit must be finite and >= 0 m/s^2, got {accel_limit!r}")
        self.max_change = np.where(accel > 0, accel * self.dt, np.inf)  # (N,) [m/s] per step
        self.gain = np.broadcast_to(lag_gain(time_constant, self.dt), (n,)).copy()
        self.latency = np.broadcast_to(np.asarray(latency, dtype=int), (n,)).copy()
        if np.any(self.latency < 0):
            raise ValueError(f"latency must be >= 0 steps, got {latency!r}")
        self.depth = int(self.latency.max(initial=0))
        self.active = bool(self.depth > 0 or np.any(self.gain < 1.0))
        self.reset()

    @classmethod
    def matching(cls, actuators, params: RobotParams) -> "ActuatorPredictor":
        """A predictor with the lag and latency of each robot of a
        :class:`mrnav_sim.sim.disturbances.Actuators` (training rollouts: the
        controller knows its robot's actuator model, not its noise)."""
        pred = cls(actuators.n, params, actuators.dt, 0.0, actuators.latency)
        pred.gain = np.asarray(actuators.lag_gain, dtype=float).copy()
        pred.active = bool(pred.depth > 0 or np.any(pred.gain < 1.0))
        return pred

    def reset(self) -> None:
        """Forget the commands in flight (start of a path: the robot at rest, nothing sent)."""
        self.sent = np.zeros((self.depth, self.n, 2))  # row j: sent j + 1 steps ago

    def predict(self, poses: np.ndarray, measured: np.ndarray, ref_poses: np.ndarray, ref_speeds: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poses, wheel speeds and reference poses at ``k + L``.

        Parameters
        ----------
        poses : (N, 3) pose estimates at k [m, m, rad]
        measured : (N, 2) encoder wheel speeds w(k) [m/s]
        ref_poses : (N, 3) reference poses at k
        ref_speeds : (N, 2) reference wheel speeds from k to k + 1 [m/s]

        Returns
        -------
        poses (N, 3), wheels (N, 2) [m/s], ref_poses (N, 3), each at ``k + L`` of its robot.
        """
        pose = np.array(poses, dtype=float).reshape(self.n, 3)
        wheels = np.array(measured, dtype=float).reshape(self.n, 2)
        ref = np.array(ref_poses, dtype=float).reshape(self.n, 3)
        speeds = np.asarray(ref_speeds, dtype=float).reshape(self.n, 2)
        g = self.gain[:, None]
        limit = self.max_change[:, None]
        limited = bool(np.isfinite(limit).any())
        for j in range(self.depth):
            moving = (self.latency > j)[:, None]           # robots with a (j+1)-th command in flight
            target = self.sent[np.maximum(self.latency - 1 - j, 0), np.arange(self.n)]
            change = g * (target - wheels)
            nxt = wheels + (np.clip(change, -limit, limit) if limited else change)
            wheels = np.where(moving, nxt, wheels)
            pose = np.where(moving, step(pose, wheels, self.dt, self.params), pose)
            ref = np.where(moving, step(ref, speeds, self.dt, self.params), ref)
        return pose, wheels, ref

    def invert(self, desired: np.ndarray, wheels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands (N, 2) [m/s] making the lagged wheels at ``wheels`` reach ``desired`` in one step, and saturated (N,)."""
        u = wheels + (np.asarray(desired, dtype=float) - wheels) / self.gain[:, None]
        return saturate(u, self.params.max_wheel_speed)

    def sent_command(self, commands: np.ndarray) -> None:
        """Record the commands (N, 2) [m/s] sent at this sample (they are now in flight)."""
        if self.depth:
            self.sent[1:] = self.sent[:-1].copy()
            self.sent[0] = np.asarray(commands, dtype=float).reshape(self.n, 2)
