"""Closed-loop simulation of one robot on a timed reference with any controller, and its metrics.

Pure numpy, no ROS. The robot model is :func:`mrnav_sim.model.kinematics.step`
(paper Eqs. 1 to 3).

Protocol (the ``track`` command's contract)
-------------------------------------------
The reference is K positions sampled every ``dt``. Reference poses take the
chord headings of :func:`mrnav_sim.model.kinematics.reference_wheel_speeds`
(sample 0: the heading of the first segment). With the reference's own
headings (``turn_yaw``, a ``t,x,y,yaw`` CSV) its turns in place are kept, and
the steps that turn in place are commanded by the in-place rotation law, as in
the graph (:class:`mrnav_controller.control.rotation.TurnSwitch`), and the
yaw errors are taken against them, as the graph takes them against the plan's
(a tangent heading differs from the chord's on tight arcs); without them a
robot at rest keeps its heading and the yaw errors are against the chords. The robot starts at reference
pose 0 plus ``initial_offset`` and at rest (measured wheel speeds zero). For
k = 0 .. K-2 the controller gets pose k, reference pose k, the reference
wheel speeds from k to k+1 and the wheel speeds measured over the previous
step, and its command moves the robot to pose k+1. With ``wheel_noise`` f
the wheels actually turn at ``command * (1 + f * n)``, n ~ N(0, 1) drawn per
wheel and step (seeded); the measured speeds are the actual ones (saturated by the
robot to its limit). Errors
(reference minus robot, map frame) are taken at all K samples.

With ``disturbances`` (:class:`mrnav_sim.sim.disturbances.Disturbances`, the
scenario's section) the command goes through the simulator's disturbance core
instead (drop, latency, lag, acceleration limit, slip and noise), the
measured speeds are the wheel encoders' (after the lag, before the slip), and
the controller sees the odometry estimate (drift and noise) while the errors
are taken against the true pose (``errors``) and against the estimate
(``estimate_errors``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrnav_sim.sim.disturbances import Actuators, Disturbances, Odometry, drift_of
from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds, saturate, step, wrap_angle
from mrnav_sim.model.turn_errors import initial_turn_yaw, turn_in_place_steps

from mrnav_controller.control.controllers import TrackingController
from mrnav_controller.control.rotation import RotationGains, TurnSwitch


@dataclass
class TrackingRun:
    """Arrays of one closed-loop run (K samples, K-1 steps).

    Attributes
    ----------
    t : (K,) sample times [s] from 0
    ref_poses : (K, 3) reference poses [m, m, rad]
    poses : (K, 3) true robot poses [m, m, rad]
    commands : (K-1, 2) commanded wheel speeds [m/s] (after the controller's clamp)
    applied : (K-1, 2) wheel speeds actually applied (with noise, limited by the robot to ``max_wheel_speed``) [m/s];
        the controller measures these
    saturated : (K-1,) bool, the controller's request exceeded the limit (its own clamp said so, or the robot limited
        the command)
    step_times : (K-1,) wall-clock seconds spent in the controller per step
    estimates : (K, 3) poses the controller saw (odometry estimate; ``poses`` without disturbances)
    ref_yaw : (K,) the reference's own headings [rad] the yaw errors are taken against (a ``t,x,y,yaw``
        reference's, as the graph takes them against the plan's; None: the headings of ``ref_poses``)
    """

    t: np.ndarray
    ref_poses: np.ndarray
    poses: np.ndarray
    commands: np.ndarray
    applied: np.ndarray
    saturated: np.ndarray
    step_times: np.ndarray
    estimates: np.ndarray | None = None
    ref_yaw: np.ndarray | None = None

    def _errors(self, poses: np.ndarray) -> np.ndarray:
        e = self.ref_poses - poses
        if self.ref_yaw is not None:
            e[:, 2] = self.ref_yaw - poses[:, 2]
        e[:, 2] = wrap_angle(e[:, 2])
        return e

    @property
    def errors(self) -> np.ndarray:
        """(K, 3) map-frame errors ``ref - robot`` against the true pose [m, m, rad] (yaw wrapped)."""
        return self._errors(self.poses)

    @property
    def estimate_errors(self) -> np.ndarray:
        """(K, 3) map-frame errors ``ref - estimate`` against the pose the controller saw [m, m, rad]."""
        return self._errors(self.poses if self.estimates is None else self.estimates)


def simulate(xy: np.ndarray, dt: float, params: RobotParams, controller: TrackingController,
             initial_offset: tuple[float, float, float] = (0.0, 0.0, 0.0), wheel_noise: float = 0.0,
             seed: int = 0, timer=None, disturbances: Disturbances | None = None,
             turn_yaw: np.ndarray | None = None, rotation: RotationGains = RotationGains()) -> TrackingRun:
    """Run ``controller`` on the reference ``xy`` (K, 2) [m] sampled every ``dt`` [s] (see the module docstring);
    ``turn_yaw`` (K,) [rad]: the reference's own headings (its turns in place, tracked with ``rotation``)."""
    import time as _time

    clock = timer or _time.perf_counter
    xy = np.asarray(xy, dtype=float)
    if turn_yaw is None:
        ref_poses, ref_speeds = reference_wheel_speeds(xy, dt, params)
    else:
        turn_yaw = np.unwrap(np.asarray(turn_yaw, dtype=float))
        ref_poses, ref_speeds = reference_wheel_speeds(xy, dt, params, initial_yaw=initial_turn_yaw(xy, turn_yaw),
                                                       turn_yaw=turn_yaw)
    turns = TurnSwitch(controller, turn_in_place_steps(ref_poses), dt, params, rotation)
    k_samples = ref_poses.shape[0]
    rng = np.random.default_rng(seed)
    poses = np.empty((k_samples, 3))
    poses[0] = ref_poses[0] + np.asarray(initial_offset, dtype=float)
    poses[0, 2] = wrap_angle(poses[0, 2])
    commands = np.zeros((k_samples - 1, 2))
    applied = np.zeros((k_samples - 1, 2))
    saturated = np.zeros(k_samples - 1, dtype=bool)
    step_times = np.zeros(k_samples - 1)
    measured = np.zeros(2)
    disturbed = disturbances is not None and disturbances.active
    if disturbed:
        actuators = Actuators.from_config(disturbances, 1, dt)
        odometry = Odometry.from_config(disturbances, 1, dt)
    estimates = poses.copy() if disturbed else poses
    controller.reset()
    for k in range(k_samples - 1):
        t0 = clock()
        cmd, sat = turns.command(k, estimates[k], ref_poses, ref_speeds, measured)
        step_times[k] = clock() - t0
        commands[k] = cmd
        limited, over = saturate(np.asarray(cmd, dtype=float), params.max_wheel_speed)
        saturated[k] = bool(sat) or bool(over)  # (a controller that does not limit its own commands: the robot does)
        if disturbed:
            ground = actuators.apply(np.asarray(cmd, dtype=float)[None, :])
            actual = actuators.wheels[0]
            poses[k + 1] = step(poses[k], ground[0], dt, params)
            estimates[k + 1] = odometry.observe(poses[k + 1][None, :])[0]
        else:
            if wheel_noise > 0:
                actual, _ = saturate(cmd * (1.0 + wheel_noise * rng.standard_normal(2)), params.max_wheel_speed)
            else:
                actual = limited
            poses[k + 1] = step(poses[k], actual, dt, params)
        applied[k] = actual
        measured = actual
    return TrackingRun(t=np.arange(k_samples) * dt, ref_poses=ref_poses, poses=poses, commands=commands,
                       applied=applied, saturated=saturated, step_times=step_times,
                       estimates=None if disturbances is None else (estimates if disturbed else poses.copy()),
                       ref_yaw=turn_yaw)


def metrics(run: TrackingRun, with_offset: bool = False, settle_time: float = 5.0) -> dict:
    """The result fields of the ``track`` command.

    ``steps`` is the number of control steps (K-1); the errors are over all K
    samples, map frame, reference minus robot. ``max_position_error_after_5s_m``
    (only with ``with_offset``) is the largest position error at samples with
    ``t >= settle_time``.
    """
    e = run.errors
    pos = np.hypot(e[:, 0], e[:, 1])
    out = {
        "steps": int(run.commands.shape[0]),
        "max_abs_error_x_m": float(np.max(np.abs(e[:, 0]))),
        "max_abs_error_y_m": float(np.max(np.abs(e[:, 1]))),
        "max_abs_error_yaw_rad": float(np.max(np.abs(e[:, 2]))),
        "rms_error_position_m": float(np.sqrt(np.mean(pos ** 2))),
        "final_position_error_m": float(pos[-1]),
        "max_abs_wheel_speed_mps": float(np.max(np.abs(run.commands))) if run.commands.size else 0.0,
        "saturated_steps": int(np.count_nonzero(run.saturated)),
    }
    if with_offset:
        late = run.t >= settle_time - 1e-9
        out["max_position_error_after_5s_m"] = float(np.max(pos[late])) if np.any(late) else float("nan")
    if run.estimates is not None:
        est = run.estimate_errors
        drift_xy, drift_yaw = drift_of(run.estimates, run.poses)
        out.update({
            "max_position_error_m": float(np.max(pos)),
            "estimate_max_abs_error_x_m": float(np.max(np.abs(est[:, 0]))),
            "estimate_max_abs_error_y_m": float(np.max(np.abs(est[:, 1]))),
            "estimate_max_abs_error_yaw_rad": float(np.max(np.abs(est[:, 2]))),
            "max_odom_drift_m": float(np.max(drift_xy)),
            "max_odom_drift_yaw_rad": float(np.max(drift_yaw)),
        })
    return out
