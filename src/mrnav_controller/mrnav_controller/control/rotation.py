"""The in-place rotation law: tracks a turn in place of the reference (zero speed, turning on the spot).

Pure numpy, no ROS, independent of the network. The MERNN's inputs (the Eq. 6
errors in the robot frame and the reference wheel speeds) were never trained on
a reference that turns without moving, so while the reference's current step is
a turn in place the controller uses this law instead (see
:mod:`mrnav_controller.control.session`)::

    w = w_r + k_heading e(k) + k_derivative (e(k) - e(k-1)) / T    turn rate [rad/s]
    v = v_r + k_position e_x                                        speed [m/s]
    (v_left, v_right) = (v - w l / 2, v + w l / 2), scaled together to the wheel-speed limit

with ``(v_r, w_r)`` the body velocity of the reference wheel speeds (``v_r`` = 0 in a turn,
``w_r`` its feedforward turn rate), ``e(k)`` the heading error of Eq. 6 at this sample and
``e(k-1)`` at the previous one (the derivative term; none at the first sample of a turn), ``T`` the
sample time and ``e_x`` the along-track error of Eq. 6 (a differential drive cannot correct a
sideways error on the spot; the along-track term holds it on its position against slip). At the
end of a turn the reference turn rate has ramped down to 0 and the heading error is small, so the
wheel speeds are near zero where the tracking controller takes over from rest: no wheel-speed jump.

With the kinematic model (Eq. 3) the heading error evolves as
``e(k+1) = (1 - k_heading T - k_derivative) e(k) + k_derivative e(k-1)`` (zero when it starts at
zero: the feedforward alone tracks the turn exactly); with the defaults (T = 0.1 s) its poles are
0.5 and -0.2. Under the realistic disturbance profile (1 step of command latency, 0.1 s actuator
lag) the loop becomes oscillatory from k_heading ~ 10 / s and unstable at 14 / s (bench/tracking.py).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, body_velocity, saturate, wheel_speeds_from_body, wrap_angle

from mrnav_controller.control.controllers import TrackingController, command_at, reference_ahead
from mrnav_controller.network.features import robot_frame_errors


@dataclass(frozen=True)
class RotationGains:
    """Gains of the in-place rotation law.

    Attributes
    ----------
    k_heading : float
        Heading-error gain [1/s].
    k_derivative : float
        Heading-error derivative gain [1] (per heading-error change over one sample, times 1/T).
    k_position : float
        Along-track position gain [1/s].
    """

    k_heading: float = 6.0
    k_derivative: float = 0.1
    k_position: float = 2.0

    def __post_init__(self) -> None:
        for name in ("k_heading", "k_derivative", "k_position"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"rotation gain {name!r} must be finite and >= 0, got {value!r}")


def rotation_wheel_speeds(errors: np.ndarray, ref_speeds: np.ndarray, previous_heading_error: Optional[float],
                          dt: float, params: RobotParams,
                          gains: RotationGains = RotationGains()) -> tuple[np.ndarray, bool]:
    """Wheel speeds of the in-place rotation law (module docstring), saturated.

    Parameters
    ----------
    errors : (3,) array
        Eq. 6 errors ``[ex [m], ey [m], e_theta [rad]]``.
    ref_speeds : (2,) array [m/s]
        Reference wheel speeds of this step (a turn: ``-w_r l / 2, +w_r l / 2``).
    previous_heading_error : float [rad] or None
        ``e_theta`` at the previous sample of the turn (None at its first sample: no derivative term).
    dt : float
        Sample time T [s], > 0.
    params : RobotParams
    gains : RotationGains

    Returns
    -------
    wheel_speeds : (2,) array [m/s]
    saturated : bool
        Whether the request exceeded the wheel-speed limit.
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    ex, eth = float(errors[0]), float(errors[2])
    v_r, w_r = body_velocity(np.asarray(ref_speeds, dtype=float), params)
    w = w_r + gains.k_heading * eth
    if previous_heading_error is not None:
        w += gains.k_derivative * float(wrap_angle(eth - previous_heading_error)) / dt
    v = v_r + gains.k_position * ex
    speeds, sat = saturate(wheel_speeds_from_body(v, w, params), params.max_wheel_speed)
    return np.asarray(speeds, dtype=float), bool(sat)



class TurnSwitch:
    """The command of each reference step: the rotation law in a turn in place, else the tracking controller.

    One object per run of one reference (the graph's :class:`.session.TrackingSession` and the ``track``
    command's :func:`..evaluation.tracking.simulate` both use it). After a turn the controller is reset and
    starts afresh, from rest.

    Parameters
    ----------
    controller : TrackingController
    turning : (K-1,) bool
        Steps of the reference that turn in place (:func:`mrnav_sim.model.turn_errors.turn_in_place_steps`).
    dt : float
        Sample time [s].
    params : RobotParams
    gains : RotationGains
    """

    def __init__(self, controller: TrackingController, turning: np.ndarray, dt: float, params: RobotParams,
                 gains: RotationGains = RotationGains()) -> None:
        self.controller, self.turning = controller, np.asarray(turning, dtype=bool)
        self.dt, self.params, self.gains = float(dt), params, gains
        self.heading_error: Optional[float] = None  # e_theta at the previous step of the turn under way [rad]

    @property
    def predictor(self):
        """The tracking controller's actuator predictor when it has one that acts (lag or latency), else None: the
        rotation law then sees the robot through it too (:class:`.controllers.PredictiveController`)."""
        pred = getattr(self.controller, "predictor", None)
        return pred if pred is not None and pred.active else None

    def predicted(self, pose: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pose (3,) and wheel speeds (2,) [m/s] once the commands in flight have acted (the predictor's; as given
        without one)."""
        pred = self.predictor
        if pred is None:
            return np.asarray(pose, dtype=float), np.asarray(measured, dtype=float)
        p, w, _ = pred.predict(np.asarray(pose, dtype=float)[None], np.asarray(measured, dtype=float)[None],
                               np.zeros((1, 3)), np.zeros((1, 2)))
        return p[0], w[0]

    def rest_pose(self, pose: np.ndarray, measured: np.ndarray) -> np.ndarray:
        """Pose (3,) [m, m, rad] where the robot comes to rest if zero is commanded from now on: after the commands in
        flight (:meth:`predicted`), its lagged wheels coast down, ``T (1 - g) / g`` times their speed more (the sum
        of ``(1 - g)^j``, ``g`` the lag's per-step gain); ``pose`` itself without a predictor."""
        pred = self.predictor
        if pred is None:
            return np.asarray(pose, dtype=float)
        p, w = self.predicted(pose, measured)
        g = float(pred.gain[0])
        coast = self.dt * (1.0 - g) / g
        v, omega = body_velocity(w, self.params)
        return np.array([p[0] + v * coast * np.cos(p[2]), p[1] + v * coast * np.sin(p[2]), p[2] + omega * coast])

    def rotate(self, pose: np.ndarray, ref_pose: np.ndarray, ref_speeds: np.ndarray,
               measured: Optional[np.ndarray] = None) -> tuple[np.ndarray, bool]:
        """The rotation law's wheel speeds [m/s] towards ``ref_pose`` (3,) with ``ref_speeds`` (2,), and saturation.

        With the controller's actuator predictor (:attr:`predictor`) and the ``measured`` wheel speeds (2,) [m/s], the
        law acts on the pose where the command will act, ``ref_pose`` and ``ref_speeds`` being the reference's there,
        and the lag is inverted (without it, 3 steps of latency and a 0.2 s lag made a turn diverge: a robot drove
        metres through walls)."""
        pred = self.predictor
        if pred is None or measured is None:
            errors = np.array(robot_frame_errors(pose, ref_pose))
            cmd, sat = rotation_wheel_speeds(errors, ref_speeds, self.heading_error, self.dt, self.params, self.gains)
            self.heading_error = float(errors[2])
            return cmd, sat
        p, w = self.predicted(pose, measured)
        errors = np.array(robot_frame_errors(p, ref_pose))
        desired, sat = rotation_wheel_speeds(errors, ref_speeds, self.heading_error, self.dt, self.params, self.gains)
        self.heading_error = float(errors[2])
        cmd, limited = pred.invert(desired[None], w[None])
        pred.sent_command(cmd)
        return cmd[0], bool(sat or limited[0])

    def command(self, i: int, pose: np.ndarray, ref_poses: np.ndarray, ref_speeds: np.ndarray,
                measured: np.ndarray) -> tuple[np.ndarray, bool]:
        """Wheel speeds [m/s] (2,) and saturation for step ``i`` of ``ref_poses`` (K, 3) / ``ref_speeds`` (K-1, 2)
        from ``pose`` (3,), with ``measured`` (2,) the wheel speeds of the previous step."""
        if self.turning[i]:
            pred = self.predictor
            if pred is None:
                return self.rotate(pose, ref_poses[i], ref_speeds[i])
            ahead, speeds = reference_ahead(ref_poses, ref_speeds, i, int(pred.latency[0]))
            return self.rotate(pose, ahead, speeds, measured)
        if self.heading_error is not None:  # the turn is over: the tracking controller starts afresh, from rest
            self.heading_error = None
            # (its predictor keeps the commands in flight, the rotation law's: the robot is not at rest yet)
            getattr(self.controller, "inner", self.controller).reset()
        return command_at(self.controller, i, pose, ref_poses, ref_speeds, measured)
