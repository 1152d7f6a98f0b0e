"""One interface over the tracking controllers (MERNN, Kanayama, feedforward, teacher).

Pure numpy, no ROS. A controller is an object with explicit per-path memory:
``reset()`` at the start of a path, then per sample
``command(pose, ref_pose, ref_speeds, measured) -> (wheel_speeds, saturated)``.
The MERNN controller owns the recurrent state of its (stateless) policy.
"""
from __future__ import annotations

from typing import Optional, Protocol

import numpy as np

from mrnav_sim.model.kinematics import RobotParams

from mrnav_controller.control.baselines import KanayamaGains, feedforward_wheel_speeds, kanayama_wheel_speeds
from mrnav_controller.network.features import FEATURES, full_features, layout_columns, robot_frame_errors
from mrnav_controller.network.model_file import MernnModel, load_model
from mrnav_controller.control.predictor import ActuatorPredictor
from mrnav_controller.training.teacher import teacher_wheel_speeds

CONTROLLERS = ("mernn", "kanayama", "feedforward")


class TrackingController(Protocol):
    """What :mod:`mrnav_controller.evaluation.tracking` and the node need from a controller."""

    name: str

    def reset(self) -> None:
        """Forget the past (start of a new path)."""

    def command(self, pose: np.ndarray, ref_pose: np.ndarray, ref_speeds: np.ndarray,
                measured: np.ndarray) -> tuple[np.ndarray, bool]:
        """Wheel speeds [m/s] (2,) for this sample and whether they were saturated.

        Parameters
        ----------
        pose : (3,) robot pose [m, m, rad] at sample k
        ref_pose : (3,) reference pose at sample k
        ref_speeds : (2,) reference wheel speeds moving reference k to k+1 [m/s]
        measured : (2,) measured wheel speeds V_L(k), V_R(k) [m/s]
        """


class MernnController:
    """The MERNN policy as a tracking controller; holds the recurrent state."""

    name = "mernn"

    def __init__(self, model: MernnModel) -> None:
        self.model = model
        self.policy = model.policy()
        self._columns = np.array(layout_columns(model.layout))
        self._all = len(self._columns) == len(FEATURES) and np.all(self._columns == np.arange(len(FEATURES)))
        self.state = self.policy.reset()

    def reset(self) -> None:
        self.state = self.policy.reset()

    def command(self, pose, ref_pose, ref_speeds, measured):
        feats = full_features(measured, robot_frame_errors(pose, ref_pose), ref_speeds)
        inputs = feats if self._all else feats[self._columns]
        raw, self.state = self.policy.raw_step(inputs, self.state)
        peak = max(abs(raw[0]), abs(raw[1]))
        limit = self.policy.max_wheel_speed
        if peak > limit:
            return raw * (limit / peak), True
        return raw, False


class KanayamaController:
    """Kanayama's law with feedforward (stateless)."""

    name = "kanayama"

    def __init__(self, params: RobotParams, gains: KanayamaGains = KanayamaGains()) -> None:
        self.params = params
        self.gains = gains

    def reset(self) -> None:
        pass

    def command(self, pose, ref_pose, ref_speeds, measured):
        return kanayama_wheel_speeds(np.array(robot_frame_errors(pose, ref_pose)), ref_speeds, self.params,
                                     self.gains)


class FeedforwardController:
    """Open-loop numerical inverse kinematics (ignores the pose)."""

    name = "feedforward"

    def __init__(self, params: RobotParams) -> None:
        self.params = params

    def reset(self) -> None:
        pass

    def command(self, pose, ref_pose, ref_speeds, measured):
        return feedforward_wheel_speeds(ref_speeds, self.params)


class TeacherController:
    """The teacher law of the training data (see :mod:`mrnav_controller.training.teacher`)."""

    name = "teacher"

    def __init__(self, params: RobotParams, gain: float, lookahead: float) -> None:
        self.params = params
        self.gain = gain
        self.lookahead = lookahead

    def reset(self) -> None:
        pass

    def command(self, pose, ref_pose, ref_speeds, measured):
        errors = np.array([robot_frame_errors(pose, ref_pose)])
        speeds = teacher_wheel_speeds(errors, np.asarray(ref_speeds)[None, :], self.params, self.gain,
                                      self.lookahead)[0]
        return speeds, False


class PredictiveController:
    """Any controller behind the actuator predictor (:mod:`mrnav_controller.control.predictor`).

    The inner controller sees the pose, wheel speeds and reference where the
    robot will be when the command acts (``L`` steps of latency later) and asks
    for the wheel speeds of an ideal robot; the lag inversion turns them into
    the command. With ``time_constant_s = 0`` and ``latency_steps = 0`` it is
    the inner controller unchanged.
    """

    def __init__(self, inner: TrackingController, params: RobotParams, sample_time: float,
                 time_constant_s: float = 0.0, latency_steps: int = 0, accel_limit_mps2: float = 0.0) -> None:
        self.inner = inner
        self.name = inner.name
        self.time_constant_s, self.latency_steps = float(time_constant_s), int(latency_steps)
        self.accel_limit_mps2 = float(accel_limit_mps2)
        self.predictor = ActuatorPredictor(1, params, sample_time, time_constant_s, latency_steps, accel_limit_mps2)

    @property
    def preview_steps(self) -> int:
        """How far ahead [steps] the reference is wanted (:func:`command_at`): the latency, the step the command acts in."""
        return self.latency_steps if self.predictor.active else 0

    @property
    def model(self) -> MernnModel:
        """The inner controller's model (MERNN only)."""
        return self.inner.model

    def reset(self) -> None:
        self.inner.reset()
        self.predictor.reset()

    def command(self, pose, ref_pose, ref_speeds, measured, ahead=None):
        """As :meth:`TrackingController.command`; ``ahead``: the reference pose (3,) and wheel speeds (2,) of sample
        ``k + L`` (:func:`reference_ahead`), the step the command acts in. Without it the reference is moved ``L``
        steps at the speeds of sample k, and the inner controller gets those (stale when the reference's speed
        changes)."""
        if not self.predictor.active:
            return self.inner.command(pose, ref_pose, ref_speeds, measured)
        p, w, r = self.predictor.predict(pose, measured, ref_pose, ref_speeds)
        if ahead is not None:
            r, ref_speeds = np.asarray(ahead[0], dtype=float)[None, :], np.asarray(ahead[1], dtype=float)
        desired, sat = self.inner.command(p[0], r[0], ref_speeds, w[0])
        cmd, limited = self.predictor.invert(np.asarray(desired, dtype=float)[None, :], w)
        self.predictor.sent_command(cmd)
        return cmd[0], bool(sat or limited[0])


def reference_ahead(ref_poses: np.ndarray, ref_speeds: np.ndarray, k: int, steps: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Reference pose (3,) of sample ``k + steps`` and wheel speeds (2,) of that step (from (K, 3) poses and
    (K-1, 2) speeds); past the end, the last pose at rest (zero speeds)."""
    j = k + steps
    if j <= ref_speeds.shape[0] - 1:
        return ref_poses[j], ref_speeds[j]
    return ref_poses[-1], np.zeros(2)


def command_at(controller: TrackingController, k: int, pose: np.ndarray, ref_poses: np.ndarray,
               ref_speeds: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, bool]:
    """``controller``'s command at reference sample ``k`` of the whole reference ((K, 3) poses, (K-1, 2) speeds).

    A controller with ``preview_steps`` > 0 (behind the actuator predictor: the latency) also gets the reference
    of the step its command acts in (:func:`reference_ahead`); the others the reference of sample k.
    """
    steps = int(getattr(controller, "preview_steps", 0))
    if steps <= 0:
        return controller.command(pose, ref_poses[k], ref_speeds[k], measured)
    return controller.command(pose, ref_poses[k], ref_speeds[k], measured,
                              ahead=reference_ahead(ref_poses, ref_speeds, k, steps))


def with_actuator_model(controller: TrackingController, params: RobotParams, sample_time: float,
                        disturbances=None) -> TrackingController:
    """``controller`` behind the actuator predictor of ``disturbances``' lag and latency (and its wheel acceleration
    limit, which the prediction then applies as the simulator does).

    ``disturbances`` is a :class:`mrnav_sim.sim.disturbances.Disturbances` (the
    scenario's section) or None; without lag and latency the controller is
    returned unchanged.
    """
    if disturbances is None:
        return controller
    tau, latency = disturbances.actuator_time_constant_s, disturbances.command_latency_steps
    if tau <= 0 and latency <= 0:
        return controller
    return PredictiveController(controller, params, sample_time, tau, latency, disturbances.wheel_accel_limit_mps2)


def make_controller(name: str, params: RobotParams, model: Optional[MernnModel] = None,
                    model_path: Optional[str] = None, sample_time: Optional[float] = None) -> TrackingController:
    """Build a controller by name (``mernn``, ``kanayama`` or ``feedforward``).

    For ``mernn`` the model is ``model`` or loaded from ``model_path`` (None:
    the shipped default) and checked against ``params`` (wheel base, speed limit) and, when given,
    ``sample_time`` [s].

    Raises
    ------
    ValueError
        For an unknown name.
    mrnav_controller.network.model_file.ModelError
        For a model that cannot be used.
    """
    if name == "mernn":
        if model is None:
            model = load_model(model_path, params, sample_time)
        else:  # (the robot always; the sample time where it is given)
            model.check_robot(params, sample_time)
        return MernnController(model)
    if name == "kanayama":
        return KanayamaController(params)
    if name == "feedforward":
        return FeedforwardController(params)
    raise ValueError(f"unknown controller {name!r} (one of: {', '.join(CONTROLLERS)})")
