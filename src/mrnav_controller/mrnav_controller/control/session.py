"""The controller node's logic without ROS: plan validation, timed reference, state machine, homing, resume.

Pure numpy, no rclpy. The node converts messages to the plain values used
here and back; everything that can go wrong is decided and explained here.

States (values equal to ``mrnav_msgs/ControllerStatus``)
--------------------------------------------------------
``WAITING_FOR_PLAN`` (no valid plan yet), ``HOLDING`` (before the plan's
first stamp), ``TRACKING`` (following the timed reference), ``HOMING``
(after the reference's end: closing the remaining distance to the goal),
``GOAL_REACHED`` (within ``goal_tolerance``; latched until a new plan),
``FAULT`` (bad plan, bad odometry, or no usable controller). Every state
except TRACKING and HOMING commands zero wheel speeds.

Timed reference
---------------
A plan is K poses with strictly increasing stamps [s]. It is resampled
(linear interpolation of x, y) on the control grid ``t0 + i T`` (``t0`` =
first stamp, ``T`` = sample time) and given chord headings and reference
wheel speeds by :func:`mrnav_sim.model.kinematics.reference_wheel_speeds`, exactly
as in training and in :mod:`mrnav_controller.evaluation.tracking`. At time t the
reference is sample ``i = round((t - t0) / T)``.

Turns in place
--------------
Where two plan poses share a position and their orientations differ, the
reference turns on the spot to the plan's orientation (the planner's start and
goal turns, :mod:`mrnav_planner.path.turns`): the headings come from the plan's
yaws there (``turn_yaw`` of ``reference_wheel_speeds``), so the reference wheel
speeds are ``-+ w l / 2``. While the current reference step is such a turn the
command comes from the in-place rotation law
(:mod:`mrnav_controller.control.rotation`), not from the tracking controller;
the tracking controller's memory is reset when the turn ends and it takes over
from rest. When the reference ends with a turn (a goal yaw), the goal is reached
only once the heading is also within ``heading_tolerance`` of the last
orientation; until then (HOMING) the rotation law keeps turning towards it.

Resume (re-timing)
------------------
A controller started in the middle of a run (its predecessor killed, the
robot standing still meanwhile) finds the timed reference far ahead of the
robot. Whenever, while tracking, the robot is more than ``retime_distance``
from the timed reference pose and the closest point of the path already due
(indices ``0..i``) is less than half as far, the rest of the reference is
re-timed to start from that closest point now (``t0 := t - j T``), the
recurrent state is reset, and a log line says so. The same applies after
the reference's end when the robot is still more than ``retime_distance``
from the goal.

Take-over (re-planning at run time)
-----------------------------------
A re-planned reference keeps the current one unchanged up to its switch
time (see :mod:`mrnav_planner.live.replan`). A new plan that starts at the
same stamp as the current one, or a whole number of samples later but not
after the latest odometry (a re-plan carries only the recent past), and agrees
with it on every reference sample both have up to one sample after the latest
odometry is *taken over*: the recurrent
state of the controller is kept (no reset, so no jump in the commands), and
the robot follows the new reference from the switch time on. Any other new
plan starts afresh (controller reset).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
from typing import Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds, saturate, wheel_speeds_from_body, wrap_angle
from mrnav_sim.model.turn_errors import initial_turn_yaw, turn_in_place_steps

from mrnav_controller.control.controllers import TrackingController
from mrnav_controller.control.rotation import RotationGains, TurnSwitch
from mrnav_controller.network.features import robot_frame_errors


class State(enum.IntEnum):
    """Controller states; the values are those of ``mrnav_msgs/ControllerStatus``."""

    WAITING_FOR_PLAN = 0
    HOLDING = 1
    TRACKING = 2
    HOMING = 3
    GOAL_REACHED = 4
    FAULT = 5


class PlanError(ValueError):
    """A plan that cannot be followed; the message is the reason."""


@dataclass(frozen=True)
class Plan:
    """A validated plan: stamps (K,) [s], positions (K, 2) [m], yaws (K,) [rad] in the map frame."""

    stamps: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray

    def same_as(self, other: Optional["Plan"]) -> bool:
        return (other is not None and self.stamps.shape == other.stamps.shape
                and np.array_equal(self.stamps, other.stamps) and np.array_equal(self.xy, other.xy))


def validate_plan(frame_id: str, expected_frame: str, stamps, xy, yaw) -> Plan:
    """Check a plan's content and return it as arrays.

    Raises
    ------
    PlanError
        Empty plan, wrong frame, NaN/inf values, or stamps not strictly increasing.
    """
    stamps = np.asarray(stamps, dtype=float).reshape(-1)
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    yaw = np.asarray(yaw, dtype=float).reshape(-1)
    if stamps.size == 0:
        raise PlanError("plan is empty (no poses)")
    if frame_id != expected_frame:
        raise PlanError(f"plan frame is {frame_id!r}, expected {expected_frame!r}")
    if xy.shape[0] != stamps.size or yaw.size != stamps.size:
        raise PlanError("plan arrays have different lengths")
    bad = ~(np.isfinite(xy).all(axis=1) & np.isfinite(yaw) & np.isfinite(stamps))
    if np.any(bad):
        raise PlanError(f"plan pose {int(np.argmax(bad))} contains NaN or infinite values")
    if stamps.size > 1 and np.any(np.diff(stamps) <= 0):
        k = int(np.argmax(np.diff(stamps) <= 0)) + 1
        raise PlanError(f"plan stamps must increase strictly (pose {k} at {stamps[k]:.3f} s follows "
                        f"{stamps[k - 1]:.3f} s)")
    return Plan(stamps=stamps, xy=xy, yaw=yaw)


@dataclass(frozen=True)
class HomingGains:
    """Go-to-goal law after the reference's end: ``v = k_rho rho cos(b)`` (limited to ``max_speed`` [m/s]),
    ``w = k_bearing b`` (limited to ``max_turn_rate`` [rad/s]), b = bearing of the goal (driving backwards
    when the goal is behind)."""

    k_rho: float = 1.0
    k_bearing: float = 3.0
    max_speed: float = 0.15
    max_turn_rate: float = 2.0


@dataclass
class StepOutput:
    """Result of one odometry sample.

    Attributes
    ----------
    wheel_speeds : (2,) array [m/s]
    state : State
    message : str
        Reason / description of the current state.
    ref_pose : (3,) array or None
        Reference pose the robot was compared against [m, m, rad] (None without a plan).
    progress : float
        Fraction 0..1 of the timed reference passed.
    distance_to_goal : float [m]
        NaN without a plan.
    logs : list of (level, text)
        Things worth a log line ("info", "warn", "error").
    """

    wheel_speeds: np.ndarray
    state: State
    message: str
    ref_pose: Optional[np.ndarray] = None
    progress: float = 0.0
    distance_to_goal: float = float("nan")
    logs: list = field(default_factory=list)


ZERO = np.zeros(2)


class TrackingSession:
    """The per-robot controller logic (see the module docstring).

    Parameters
    ----------
    params : RobotParams
    sample_time : float [s]
    controller : TrackingController or None
        None means no usable controller: every sample is a FAULT with ``fault_reason``.
    goal_tolerance : float [m]
    retime_distance : float [m]
    homing : HomingGains
    fault_reason : str
    rotation : RotationGains
        Gains of the in-place rotation law used during the reference's turns in place.
    heading_tolerance : float [rad]
        Heading tolerance at the goal of a reference that ends with a turn in place.
    fault_distance : float [m]
        A robot this far off its path (not merely behind on it), or from its goal after the reference's end, is
        lost: zero speed and FAULT from then on, until a new plan.
    """

    def __init__(self, params: RobotParams, sample_time: float, controller: Optional[TrackingController],
                 goal_tolerance: float = 0.02, retime_distance: float = 0.3, homing: HomingGains = HomingGains(),
                 fault_reason: str = "", rotation: RotationGains = RotationGains(),
                 heading_tolerance: float = 0.02, fault_distance: float = 1.0) -> None:
        self.params = params
        self.dt = float(sample_time)
        self.controller = controller
        self.goal_tolerance = float(goal_tolerance)
        self.retime_distance = float(retime_distance)
        self.homing = homing
        self.rotation = rotation
        self.heading_tolerance = float(heading_tolerance)
        self.fault_distance = max(float(fault_distance), self.retime_distance)
        self.lost = ""  # why the robot was stopped as lost (off its path, far from its goal); "" while it is not
        self.turning = np.zeros(0, dtype=bool)
        self.turns: Optional[TurnSwitch] = None  # the rotation law or the controller, step by step (per plan)
        self.fault_reason = fault_reason if controller is None else ""
        self.plan: Optional[Plan] = None
        self.plan_error = ""
        self.ref_poses = np.zeros((0, 3))
        self.ref_speeds = np.zeros((0, 2))
        self.t0 = 0.0
        self.goal_reached = False
        self._logs: list = []
        self._off_path_logged = False
        self.last_t: Optional[float] = None  # time of the latest odometry sample [s]

    # -- plan ----------------------------------------------------------------------------------------
    def set_plan(self, plan: Optional[Plan], error: str = "") -> list:
        """Take a new plan (or a rejected one, with its ``error``); returns log lines."""
        logs = []
        if plan is None:
            self.plan = None
            self.plan_error = error or "plan rejected"
            logs.append(("error", f"plan rejected: {self.plan_error}; commanding zero speed"))
            return logs
        if plan.same_as(self.plan) and not self.plan_error:
            logs.append(("info", "the same plan was received again; keeping the current progress"))
            return logs
        previous = (self.plan, self.t0, self.ref_poses) if not self.plan_error else (None, 0.0, None)
        self.plan = plan
        self.plan_error = ""
        self.goal_reached = False
        self._off_path_logged = False
        self.lost = ""
        self.t0 = float(plan.stamps[0])
        t_end = float(plan.stamps[-1])
        n = int(math.floor((t_end - self.t0) / self.dt + 1e-6)) + 1
        grid = self.t0 + np.arange(n) * self.dt
        xy = np.column_stack([np.interp(grid, plan.stamps, plan.xy[:, 0]),
                              np.interp(grid, plan.stamps, plan.xy[:, 1])])
        yaw = np.interp(grid, plan.stamps, np.unwrap(plan.yaw))
        if n >= 2:
            self.ref_poses, self.ref_speeds = reference_wheel_speeds(xy, self.dt, self.params,
                                                                     initial_yaw=initial_turn_yaw(xy, yaw),
                                                                     turn_yaw=yaw)
        else:
            self.ref_poses = np.array([[xy[0, 0], xy[0, 1], plan.yaw[0]]])
            self.ref_speeds = np.zeros((0, 2))
        self.turning = turn_in_place_steps(self.ref_poses)
        self.turns = None if self.controller is None else TurnSwitch(self.controller, self.turning, self.dt,
                                                                       self.params, self.rotation)
        takeover = self._continues(*previous)
        if self.controller is not None and not takeover:
            self.controller.reset()
        if takeover:
            logs.append(("info", f"plan taken over at {self.last_t:.2f} s: the same reference up to now, the new "
                                 "one from its switch time on (controller state kept)"))
        # the peak of what is still to drive: a taken-over plan carries the recent past (the goal server's plan
        # history), whose speeds were driven under the previous plan
        ahead = self.ref_speeds[self._sample_at(self.last_t):] if takeover else self.ref_speeds
        peak = float(np.max(np.abs(ahead))) if ahead.size else 0.0
        logs.append(("info", f"new plan: {plan.stamps.size} poses from {self.t0:.2f} s to {t_end:.2f} s, "
                             f"{n} reference samples, peak reference wheel speed {peak:.3f} m/s"
                             + (f" from {self.last_t:.2f} s on" if takeover else "")))
        if peak > self.params.max_wheel_speed:
            logs.append(("warn", f"the plan needs {peak:.3f} m/s, above the {self.params.max_wheel_speed:g} m/s "
                                 "wheel limit: commands will be saturated"))
        return logs

    def _sample_at(self, t: float) -> int:
        """Index of the reference interval [k, k + 1] that holds time ``t`` [s] (0 before the plan's start)."""
        return max(int(math.floor((t - self.t0) / self.dt + 1e-9)), 0)

    def _continues(self, old_plan: Optional[Plan], old_t0: float, old_poses: Optional[np.ndarray]) -> bool:
        """True when the new reference equals the previous one on the samples both have, from the new one's start
        (the same as the old one's, or a whole number of samples later, no later than the latest odometry: a re-plan
        carries only the recent past) up to one sample after the latest odometry: a take-over, see the module
        docstring."""
        if old_plan is None or old_poses is None or self.last_t is None or not len(old_poses):
            return False
        shift = (self.t0 - old_t0) / self.dt
        m = int(round(shift))
        if m < 0 or abs(shift - m) > 1e-6 or self.t0 > self.last_t + 1e-9:
            return False
        upto = int(math.floor((self.last_t - self.t0) / self.dt + 0.5)) + 2
        if upto <= 0:
            return False
        if m == 0:
            n = min(upto, len(old_poses))  # a robot past its old reference's end stands at its last sample
            a, b = old_poses[:n], self.ref_poses[:n]
        else:  # (the old reference held at its last sample past its end)
            n = min(upto, len(self.ref_poses))
            a, b = old_poses[np.minimum(m + np.arange(n), len(old_poses) - 1)], self.ref_poses[:n]
        return len(a) == len(b) and np.allclose(a[:, :2], b[:, :2], atol=1e-9, rtol=0.0)

    @property
    def goal(self) -> np.ndarray:
        return self.ref_poses[-1]

    # -- one sample ----------------------------------------------------------------------------------
    def start_distance(self, pose: np.ndarray) -> float:
        """Distance [m] from ``pose`` (3,) to the plan's first reference position; NaN without a plan."""
        if self.plan is None or self.ref_poses is None:
            return math.nan
        return float(math.hypot(self.ref_poses[0, 0] - pose[0], self.ref_poses[0, 1] - pose[1]))

    def update(self, t: float, pose: np.ndarray, measured: np.ndarray) -> StepOutput:
        """Command for the odometry sample at time ``t`` [s] with ``pose`` (3,) and measured wheel speeds (2,)."""
        pose = np.asarray(pose, dtype=float)
        measured = np.asarray(measured, dtype=float)
        if self.controller is None:
            return StepOutput(ZERO.copy(), State.FAULT, self.fault_reason)
        if not (math.isfinite(t) and all(map(math.isfinite, pose.tolist() + measured.tolist()))):  # 5 values: no numpy
            return StepOutput(ZERO.copy(), State.FAULT, "odometry contains NaN or infinite values",
                              logs=[("error", f"odometry at {t:.3f} s contains NaN or infinite values; "
                                              "commanding zero speed")])
        if self.plan_error:
            return StepOutput(ZERO.copy(), State.FAULT, f"plan rejected: {self.plan_error}")
        if self.plan is None:
            return StepOutput(ZERO.copy(), State.WAITING_FOR_PLAN, "waiting for a plan")
        self.last_t = float(t)
        logs: list = []
        goal_dist = float(math.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1]))
        if self.goal_reached:
            return StepOutput(ZERO.copy(), State.GOAL_REACHED, f"goal reached ({goal_dist:.3f} m from the goal)",
                              ref_pose=self.goal.copy(), progress=1.0, distance_to_goal=goal_dist)
        if self.lost:
            return StepOutput(ZERO.copy(), State.FAULT, self.lost, distance_to_goal=goal_dist)
        if t < self.t0 - 1e-9:
            return StepOutput(ZERO.copy(), State.HOLDING, f"holding until the plan starts at {self.t0:.2f} s",
                              ref_pose=self.ref_poses[0].copy(), progress=0.0, distance_to_goal=goal_dist)
        n = self.ref_poses.shape[0]
        i = int(math.floor((t - self.t0) / self.dt + 0.5))
        ref = self.ref_poses[min(i, n - 1)]
        error = float(math.hypot(ref[0] - pose[0], ref[1] - pose[1]))
        if error > self.retime_distance and n >= 2:
            i = self._maybe_retime(t, pose, min(i, n - 1), error, logs)
            if self.lost:
                return StepOutput(ZERO.copy(), State.FAULT, self.lost, distance_to_goal=goal_dist, logs=logs)
        if i < n - 1:
            cmd, what = self._command(i, pose, measured)
            progress = min(1.0, max(0.0, i / (n - 1)))
            return StepOutput(np.asarray(cmd, dtype=float), State.TRACKING, what,
                              ref_pose=self.ref_poses[i].copy(), progress=progress, distance_to_goal=goal_dist,
                              logs=logs)
        # where the robot comes to rest: with lag or latency, the commands in flight and the lagged wheels still move
        # it (counted at its goal yaw while it still turned, a robot ended 0.7 rad off it); without them, where it is
        rest = self.turns.rest_pose(pose, measured)
        rest_dist = float(math.hypot(self.goal[0] - rest[0], self.goal[1] - rest[1]))
        if goal_dist <= self.goal_tolerance and self.turning.size and self.turning[-1]:
            heading_error = float(wrap_angle(self.goal[2] - pose[2]))
            rest_error = float(wrap_angle(self.goal[2] - rest[2]))
            if max(abs(heading_error), abs(rest_error)) > self.heading_tolerance:
                cmd, _ = self._command(n - 2, pose, measured, hold=True)
                return StepOutput(cmd, State.HOMING, f"reference finished; turning to the goal yaw, "
                                                     f"{heading_error:+.3f} rad off",
                                  ref_pose=self.goal.copy(), progress=1.0, distance_to_goal=goal_dist, logs=logs)
        if goal_dist <= self.goal_tolerance < rest_dist:
            cmd, _ = self._command(n - 2, pose, measured, hold=True)  # (its position held, the heading it has)
            return StepOutput(cmd, State.HOMING, "reference finished; coming to rest at the goal",
                              ref_pose=self.goal.copy(), progress=1.0, distance_to_goal=goal_dist, logs=logs)
        if goal_dist <= self.goal_tolerance:
            self.goal_reached = True
            logs.append(("info", f"goal reached at {t:.2f} s, {goal_dist:.3f} m from the goal"))
            return StepOutput(ZERO.copy(), State.GOAL_REACHED, f"goal reached ({goal_dist:.3f} m from the goal)",
                              ref_pose=self.goal.copy(), progress=1.0, distance_to_goal=goal_dist, logs=logs)
        if goal_dist > self.fault_distance:
            return self._lose(f"{goal_dist:.2f} m from its goal at the reference's end (more than fault_distance "
                              f"{self.fault_distance:g} m): stopped, not homing blindly", goal_dist, logs, t)
        return StepOutput(self._homing_command(pose), State.HOMING,
                          f"reference finished; homing, {goal_dist:.3f} m from the goal",
                          ref_pose=self.goal.copy(), progress=1.0, distance_to_goal=goal_dist, logs=logs)

    def _command(self, i: int, pose: np.ndarray, measured: np.ndarray,
                 hold: bool = False) -> tuple[np.ndarray, str]:
        """Wheel speeds for reference step ``i``: the rotation law in a turn in place, else the controller.

        ``hold``: the rotation law towards the reference's last pose, at rest (after the final turn)."""
        if hold:
            return self.turns.rotate(pose, self.goal, ZERO, measured)[0], "tracking the timed reference (turning in place)"
        cmd, _ = self.turns.command(i, pose, self.ref_poses, self.ref_speeds, measured)
        return cmd, "tracking the timed reference (turning in place)" if self.turning[i] else "tracking the timed reference"

    def _maybe_retime(self, t: float, pose: np.ndarray, i: int, error: float, logs: list) -> int:
        d = np.hypot(self.ref_poses[: i + 1, 0] - pose[0], self.ref_poses[: i + 1, 1] - pose[1])
        j = int(np.argmin(d))
        if d[j] >= 0.5 * error:
            off = float(np.min(np.hypot(self.ref_poses[:, 0] - pose[0], self.ref_poses[:, 1] - pose[1])))
            if off > self.fault_distance:
                self._lose(f"{off:.2f} m off its path (more than fault_distance {self.fault_distance:g} m): stopped",
                           math.nan, logs, t)
                return i
            if not self._off_path_logged:
                logs.append(("warn", f"robot is {error:.3f} m from the timed reference and {d[j]:.3f} m from the "
                                     "path: not re-timing"))
                self._off_path_logged = True
            return int(math.floor((t - self.t0) / self.dt + 0.5))
        old = self.t0
        self.t0 = t - j * self.dt
        if self.controller is not None:
            self.controller.reset()
        logs.append(("warn", f"robot is {error:.3f} m behind the timed reference at {t:.2f} s (resumed or "
                             f"stalled): re-timed the rest of the reference from path point {j} "
                             f"({self.ref_poses[j, 0]:.3f}, {self.ref_poses[j, 1]:.3f}) m, {d[j]:.3f} m away; "
                             f"reference start moved from {old:.2f} s to {self.t0:.2f} s"))
        return j

    def _lose(self, why: str, goal_dist: float, logs: list, t: float) -> StepOutput:
        """Stop the robot as lost: zero speed and FAULT (``why``) until a new plan."""
        self.lost = f"lost: {why}"
        logs.append(("error", f"at {t:.2f} s the robot is {why}; commanding zero speed until a new plan"))
        return StepOutput(ZERO.copy(), State.FAULT, self.lost, distance_to_goal=goal_dist, logs=logs)

    def _homing_command(self, pose: np.ndarray) -> np.ndarray:
        g = self.homing
        dx, dy = self.goal[0] - pose[0], self.goal[1] - pose[1]
        rho = math.hypot(dx, dy)
        bearing = float(wrap_angle(math.atan2(dy, dx) - pose[2]))
        direction = 1.0
        if abs(bearing) > 0.5 * math.pi:  # goal behind: back up
            direction = -1.0
            bearing = float(wrap_angle(bearing + math.pi))
        v = direction * min(g.max_speed, g.k_rho * rho) * max(0.0, math.cos(bearing))
        w = max(-g.max_turn_rate, min(g.max_turn_rate, g.k_bearing * bearing))
        speeds, _ = saturate(wheel_speeds_from_body(v, w, self.params), self.params.max_wheel_speed)
        return speeds

    def errors(self, pose: np.ndarray, ref_pose: np.ndarray) -> tuple[tuple[float, float, float], tuple]:
        """(Eq. 6 robot-frame errors, map-frame errors) of ``pose`` against ``ref_pose``: ((ex, ey, eyaw) [m, m, rad],
        (x_ref - x, y_ref - y, yaw_ref - yaw wrapped to [-pi, pi)) [m, m, rad]); both (3,) poses [m, m, rad]."""
        robot = robot_frame_errors(pose, ref_pose)
        # the map-frame heading error is robot_frame_errors' own eyaw (the same wrap), so no array maths per sample
        emap = (float(ref_pose[0] - pose[0]), float(ref_pose[1] - pose[1]), robot[2])
        return robot, emap
