"""``controller_node``: one robot's MERNN (or baseline) trajectory-tracking controller, under ``/<robot>``.

Thin adapter around :class:`mrnav_controller.control.session.TrackingSession`.

Topics (relative names, resolved in the robot's namespace; QoS from :mod:`mrnav_sim.ros.topics`)
- subscribes ``plan`` (nav_msgs/Path, LATCHED) and ``odom`` (nav_msgs/Odometry, STREAM);
- for *every* odometry sample publishes ``wheel_cmd`` (mrnav_msgs/WheelVelocities, stamp = the
  odometry stamp, frame ``<robot>/base_link``) and, when there is a reference to compare with and the
  topic has a subscriber, ``tracking_error`` (mrnav_msgs/TrackingError, stamp = the odometry stamp, frame ``map``);
- with each ``wheel_cmd``, while the topic has a subscriber, ``cmd_vel`` (geometry_msgs/Twist: the same command as
  linear.x [m/s] and angular.z [rad/s] of the body, REP 103, what a ROS robot base or Nav2's velocity smoother
  takes);
- publishes ``controller_status`` (mrnav_msgs/ControllerStatus, LATCHED) on every state change and
  every ``status_period`` seconds of simulated (odometry) time, but not sooner than ``status_wall_period``
  seconds of wall time after the last status (:mod:`mrnav_controller.control.status_pacing`).

A repeated odometry sample (same stamp) is answered with the command already computed for it, so
the recurrent state advances exactly once per simulation step.

Parameters: :class:`mrnav_controller.controller_config.ControllerConfig`. Nothing here blocks; a
model, scenario or parameter that cannot be used puts the node in FAULT (zero commands, reason in
the status message and the log) instead of crashing.
"""
from __future__ import annotations

import hashlib
import math
import sys
import time
from pathlib import Path as FilePath
from typing import Optional

import numpy as np
from rclpy.node import Node

from geometry_msgs.msg import Twist
from mrnav_msgs.msg import ControllerStatus, TrackingError, WheelVelocities
from nav_msgs.msg import Odometry, Path

from mrnav_sim.ros import topics
from mrnav_sim.model.kinematics import RobotParams, wheel_speeds_from_body
from mrnav_sim.ros.node_main import spin_node
from mrnav_sim.ros.quick_log import QuickLogger
from mrnav_sim.ros.ros_conversions import odometry_values, path_arrays
from mrnav_sim.ros.ros_params import declare_config
from mrnav_sim.ros.step_bridge import ROW_HOOK
from mrnav_sim.ros.subscriber_count import SubscriberCount

from .controller_config import ControllerConfig
from mrnav_controller.control.controllers import PredictiveController, make_controller, with_actuator_model
from mrnav_controller.network.model_file import ModelError, default_model_path
from mrnav_controller.control.status_pacing import StatusPacer, process_wall_period
from mrnav_controller.control.session import HomingGains, PlanError, State, StepOutput, TrackingSession, validate_plan


class ControllerNode(Node):
    """The controller node (see the module docstring). ``**kwargs`` go to :class:`rclpy.node.Node`."""

    in_process = 0
    """Controller nodes alive in this process (composed: the whole fleet), for the statuses' pacing."""

    def __init__(self, node_name: str = "controller", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        ControllerNode.in_process += 1
        self._counted = True
        fault = ""
        try:
            cfg = declare_config(self, ControllerConfig)
        except ValueError as exc:
            fault = f"invalid parameters: {exc}"
            cfg = ControllerConfig()
        self.cfg = cfg
        self.robot = cfg.robot_name or self.get_namespace().strip("/").replace("/", "_") or "robot"
        self.base_frame = topics.base_frame(self.robot)
        self._quick_log = QuickLogger(self.get_logger())  # rclpy's reads the caller's source per line (0.5 ms)
        params, dt, disturbances = RobotParams(), 0.1, None
        if not fault and cfg.scenario:
            try:
                from mrnav_sim.model.scenario import ScenarioError, load_scenario

                scenario = load_scenario(cfg.scenario)
                params, dt, disturbances = scenario.robot, scenario.sample_time, scenario.disturbances
                if self.robot not in scenario.robot_names:
                    self.get_logger().warn(f"robot {self.robot!r} is not in scenario {scenario.name!r} "
                                           f"(robots: {', '.join(scenario.robot_names)})")
            except ScenarioError as exc:
                fault = f"scenario cannot be used: {exc}"
        self.params = params
        controller = None
        if not fault:
            try:
                controller = make_controller(cfg.controller, params, model_path=cfg.model_file or None,
                                             sample_time=dt)
                if cfg.controller == "mernn" and cfg.actuator_predictor:
                    controller = with_actuator_model(controller, params, dt, disturbances)
            except ModelError as exc:
                trained_for = any(q.startswith("trained for") for q in exc.problems)  # another robot or T
                fault = str(exc) + (" (train a model for this robot and sample time: python -m "
                                    "mrnav_controller.train, then bringup --model FILE; or bringup --controller "
                                    "kanayama)" if trained_for else "")
        homing = HomingGains(max_speed=cfg.homing_speed)
        self.session = TrackingSession(params, dt, controller, goal_tolerance=cfg.goal_tolerance,
                                       retime_distance=cfg.retime_distance, homing=homing, fault_reason=fault,
                                       heading_tolerance=cfg.heading_tolerance, fault_distance=cfg.fault_distance)
        self._last_state: Optional[State] = None
        self._last_message = ""
        self._pacer = StatusPacer(cfg.status_period, cfg.status_wall_period)
        self._last_odom_t: Optional[float] = None
        self._last_log = ""
        self._last_stamp: Optional[tuple[int, int]] = None  # stamp of the last odometry sample answered
        self._frames_said = False  # an odometry in other frames than map / <robot>/base_link was said (once)
        self._zero_orientation_said = False  # an odometry orientation of all zeros was said (once)
        self._newest_stamp: Optional[tuple[int, int]] = None  # newest odometry stamp seen (kept across plans)
        self._backwards_said = False  # an odometry stamp older than the newest was said (once)
        self._last_cmd: Optional[WheelVelocities] = None
        # A node that has not driven yet drives only on a plan that starts where its robot is (_stale_first_plan)
        self._plan_checked = False

        # topics.RECORD (2000 samples) as the simulator's per-step publishers: a stalled recorder loses nothing
        self.cmd_pub = self.create_publisher(WheelVelocities, topics.WHEEL_CMD, topics.RECORD)
        self.err_pub = self.create_publisher(TrackingError, topics.TRACKING_ERROR, topics.RECORD)
        self._err_listeners = SubscriberCount(self.err_pub)  # asked for every sample, so cached
        self.twist_pub = self.create_publisher(Twist, topics.CMD_VEL, topics.STREAM)
        self._twist_listeners = SubscriberCount(self.twist_pub)
        self.status_pub = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS, topics.LATCHED)
        self.create_subscription(Path, topics.PLAN, self._on_plan, topics.LATCHED)
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, topics.STREAM)
        if fault:
            self._log("error", f"FAULT: {fault}; commanding zero speed")
            self._publish_status(State.FAULT, fault, None)
        else:
            self._quick_log.info(f"{cfg.controller} controller for {self.robot}{self._model_identity()}: "
                                   f"wheel base {params.wheel_base:g} m, limit {params.max_wheel_speed:g} m/s, "
                                   f"T = {dt:g} s{self._predictor_note()}")
            self._publish_status(State.WAITING_FOR_PLAN, "waiting for a plan", None)

    def _predictor_note(self) -> str:
        """``", actuator predictor: lag TAU s, latency L steps"`` when the controller runs behind it."""
        ctrl = self.session.controller
        if not isinstance(ctrl, PredictiveController):
            return ""
        return f", actuator predictor: lag {ctrl.time_constant_s:g} s, latency {ctrl.latency_steps} steps"

    def _model_identity(self) -> str:
        """For the MERNN: ``", model FILE (sha256 XXXXXXXXXXXXXXXX, layout L)"`` (what ran, for logs and tests)."""
        if self.cfg.controller != "mernn":
            return ""
        path = FilePath(self.cfg.model_file) if self.cfg.model_file else default_model_path()
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        return f", model {path.resolve()} (sha256 {digest}, layout {self.session.controller.model.layout})"

    # -- logging / status ----------------------------------------------------------------------------
    def _log(self, level: str, text: str) -> None:
        if text == self._last_log:
            return
        self._last_log = text
        self._quick_log.log(level if level in ("error", "warn") else "info", text, 2)

    def destroy_node(self) -> None:
        if self._counted:
            self._counted = False
            ControllerNode.in_process -= 1
        super().destroy_node()

    def _publish_status(self, state: State, message: str, stamp, progress: float = 0.0,
                        distance: float = float("nan")) -> None:
        msg = ControllerStatus()
        if stamp is not None:
            msg.header.stamp = stamp
        else:
            msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = topics.MAP_FRAME
        msg.state = int(state)
        msg.progress = float(progress)
        msg.distance_to_goal = float(distance)
        msg.message = message
        self.status_pub.publish(msg)
        self._last_state = state
        self._last_message = message

    # -- callbacks -----------------------------------------------------------------------------------
    def _on_plan(self, msg: Path) -> None:
        self._last_stamp, self._last_cmd = None, None  # a new plan: every sample is computed afresh
        frame, stamps, xy, yaw = path_arrays(msg)
        try:
            plan = validate_plan(frame, topics.MAP_FRAME, stamps, xy, yaw)
            logs = self.session.set_plan(plan)
        except PlanError as exc:
            logs = self.session.set_plan(None, str(exc))
            for level, text in logs:
                self._log(level, text)
            if self.session.controller is not None:
                self._publish_status(State.FAULT, f"plan rejected: {exc}", None)
            return
        for level, text in logs:
            self._log(level, text)
        if self.session.controller is not None and self._last_state != State.TRACKING:
            t = self._last_odom_t
            state = State.HOLDING if t is None or t < self.session.t0 else State.TRACKING
            self._publish_status(state, "plan received", None)

    def _stale_first_plan(self, pose: np.ndarray) -> Optional[StepOutput]:
        """Zero speed, WAITING_FOR_PLAN, while this node has not driven yet and its plan starts more than
        ``retime_distance`` from the robot; None otherwise.

        A controller started for a robot that is already on its way (a replacement for one that died) is given the
        latched plan of its predecessor, which starts where that one started, not where the robot stands now. It
        must not drive on it (it would retime onto the old path): it waits for the plan the planner sends from where
        the robot stands. Every normal start, and every plan made from the robot's pose, starts at the robot (a plan
        that is late against the simulated time is then caught up with by retiming, as always).
        """
        if self._plan_checked or self.session.plan is None or self.session.plan_error:
            return None
        off = self.session.start_distance(pose)
        if not off > self.cfg.retime_distance:
            self._plan_checked = True
            return None
        message = (f"the plan it was given starts {off:.2f} m from the robot (a previous controller's latched plan?): "
                   "waiting for a plan from where the robot stands")
        return StepOutput(np.zeros(2), State.WAITING_FOR_PLAN, message,
                          logs=[] if self._last_state == State.WAITING_FOR_PLAN else [("warn", message)])

    def _say_odometry_oddities(self, msg: Odometry, stamp: tuple[int, int]) -> None:
        """Warn, once each, of an odometry sample in other frames than the plan's, with an orientation of all zeros (no
        rotation: its heading reads as 0 rad), or stamped before the newest sample seen (an odometry source of one's
        own out of order, or a clock gone back). The sample is tracked all the same."""
        if not self._frames_said and (msg.header.frame_id not in ("", topics.MAP_FRAME)
                                      or msg.child_frame_id not in ("", self.base_frame)):
            self._frames_said = True
            self._quick_log.warning(f"odometry in frame '{msg.header.frame_id}' for '{msg.child_frame_id}': expected "
                                    f"'{topics.MAP_FRAME}' for '{self.base_frame}' (the plan's frame; its pose is "
                                    f"taken as given there)")
        q = msg.pose.pose.orientation
        if not self._zero_orientation_said and q.x == 0.0 and q.y == 0.0 and q.z == 0.0 and q.w == 0.0:
            self._zero_orientation_said = True
            self._quick_log.warning("odometry orientation (x, y, z, w) = (0, 0, 0, 0) is not a rotation: its heading "
                                    "is read as 0 rad (the identity is w = 1)")
        if self._newest_stamp is not None and stamp < self._newest_stamp and not self._backwards_said:
            self._backwards_said = True
            self._quick_log.warning(f"odometry stamped {stamp[0] + stamp[1] * 1e-9:.3f} s after one stamped "
                                    f"{self._newest_stamp[0] + self._newest_stamp[1] * 1e-9:.3f} s: out of order, or "
                                    "the clock went back (tracked as it comes)")
        if self._newest_stamp is None or stamp > self._newest_stamp:
            self._newest_stamp = stamp

    def _on_odom(self, msg: Odometry) -> None:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if stamp == self._last_stamp and self._last_cmd is not None:
            # The same sample again (the simulator re-sends a step it has no answer for): answer it with the
            # same command, without stepping the recurrent state twice.
            self.cmd_pub.publish(self._last_cmd)
            return
        self._say_odometry_oddities(msg, stamp)
        t, pose, body = odometry_values(msg)
        if 0.0 <= self.cfg.inject_fault_at <= t:
            raise RuntimeError(f"fault injected at t = {t:.1f} s (parameter inject_fault_at)")
        v, omega = body.tolist()
        measured = wheel_speeds_from_body(v, omega, self.params) if math.isfinite(v) and math.isfinite(omega) \
            else np.full(2, np.nan)
        out: StepOutput = self._stale_first_plan(pose) or self.session.update(t, pose, measured)
        cmd = WheelVelocities()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = self.base_frame
        cmd.left = float(out.wheel_speeds[0])
        cmd.right = float(out.wheel_speeds[1])
        self.cmd_pub.publish(cmd)
        self._last_stamp, self._last_cmd = stamp, cmd
        if self._twist_listeners.count() > 0:
            self.twist_pub.publish(self._twist(cmd.left, cmd.right))
        # Only when someone listens: with 100 robots in lockstep an unread message per robot and step is a
        # measurable share of the round trip (the launcher computes the errors from the fleet steps itself).
        if out.ref_pose is not None and self._err_listeners.count() > 0:
            robot_frame, map_frame = self.session.errors(pose, out.ref_pose)
            values = robot_frame + map_frame + tuple(out.ref_pose.tolist())  # ERROR_VALUES order
            # a composed graph's bag lane takes the values as they are (step_bridge.ROW_HOOK); a message only for DDS
            batch_row = getattr(self.err_pub, ROW_HOOK, None)
            send = self.err_pub.publish if batch_row is None else batch_row(stamp[0], stamp[1], values)
            if send is not None:
                send(_error_message(msg.header.stamp, values))
        for level, text in out.logs:
            self._log(level, text)
        if out.state == State.FAULT:
            self._log("error", f"FAULT: {out.message}; commanding zero speed")
        if math.isfinite(t):
            self._last_odom_t = t
        changed = out.state != self._last_state or (out.state == State.FAULT and out.message != self._last_message)
        wall = time.monotonic()
        self._pacer.wall_period = process_wall_period(self.cfg.status_wall_period, ControllerNode.in_process,
                                                      self.cfg.status_wall_rate)
        if self._pacer.due(t, wall, changed):
            self._publish_status(out.state, out.message, msg.header.stamp, out.progress, out.distance_to_goal)
            self._pacer.published(t, wall)


    def _twist(self, left: float, right: float) -> Twist:
        """The wheel command ``left``, ``right`` [m/s] as the body's geometry_msgs/Twist [m/s, rad/s]."""
        msg = Twist()
        msg.linear.x = 0.5 * (left + right)
        msg.angular.z = (right - left) / self.params.wheel_base
        return msg


def _error_message(stamp, values: tuple) -> TrackingError:
    """A mrnav_msgs/TrackingError (frame ``map``) of the nine values in ``ERROR_VALUES`` order [m, rad]."""
    err = TrackingError()
    err.header.stamp = stamp
    err.header.frame_id = topics.MAP_FRAME
    err.ex, err.ey, err.eyaw, err.ex_map, err.ey_map, err.eyaw_map, err.x_ref, err.y_ref, err.yaw_ref = values
    return err


def main(args=None) -> int:
    """Console entry point: spin until SIGINT/SIGTERM, exit 0 without a traceback."""
    return spin_node(ControllerNode, "controller_node", args)


if __name__ == "__main__":
    sys.exit(main())
