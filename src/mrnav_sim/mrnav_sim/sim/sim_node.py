"""``sim_node``: the kinematic simulator of all robots of a scenario, and the graph's clock.

Per robot ``<r>`` it subscribes ``/<r>/wheel_cmd`` (mrnav_msgs/WheelVelocities)
and publishes ``/<r>/odom`` (nav_msgs/Odometry, frame ``map``, child
``<r>/base_link``, pose and twist filled) and ``/<r>/ground_truth`` (the same
with the true pose; the two differ only when the scenario's ``disturbances``
make the odometry drift or add noise; then ``/<r>/odom``'s pose covariance
holds the odometry model's variances of x, y and yaw, which grow with the
drift since the last fix, and is 0 where the odometry is exact). It publishes ``/clock``
(rosgraph_msgs/Clock) so every other node runs on simulated time
(``use_sim_time``), ``/tf`` (tf2_msgs/TFMessage: map -> ``<r>/base_link`` of every
robot, the pose ``/<r>/odom`` reports, one message a step while anyone subscribes),
``/mrnav/sim_status`` (mrnav_msgs/SimStatus) and, after
every step, ``/mrnav/fleet_step`` (mrnav_msgs/FleetStep: every robot's pose,
commanded and applied wheel speeds; one message records the whole fleet), each
while anyone subscribes it. ``/mrnav/fleet_steps`` (mrnav_msgs/FleetStepBatch)
carries the same records in batches, while anyone subscribes it: those since the
previous ``/mrnav/sim_status`` go out right before it (every ``status_every``
steps, at a pause, while idle, on the way out), for observers that need every
record but not each one at once (the launchers of a split graph).

Modes
-----
lockstep (default)
    At step k the node publishes every robot's odometry stamped ``k*T`` and
    advances once every live robot has answered with a command stamped
    ``k*T``, or when ``command_deadline`` of wall-clock time has passed; a
    robot that did not answer in time drives at zero speed for that step and
    the miss is logged and counted. With ``lockstep_wait_limit`` > 0 (the
    launcher's setting) a robot whose controller is still on the graph (its
    ``wheel_cmd`` has a publisher) is waited for past the deadline, up to
    that limit: a slow controller on a loaded machine costs time, not a step
    (a controller killed with SIGKILL stays on the graph until DDS drops it,
    about 20 s). Results are identical run to run whatever the machine
    load, and the graph runs as fast as it answers.
    With ``parked_realtime`` (``bringup --serve``), a step whose commands are
    all exactly zero (every robot parked) waits for the realtime timer, so a
    parked fleet runs at the realtime pace; results are unchanged.
realtime
    Steps on a wall-clock timer at ``realtime_factor / T`` with each robot's
    latest command.

Disturbances: the scenario's ``disturbances`` section (wheel slip and
noise, actuator lag, command latency and drops, odometry drift,
:mod:`mrnav_sim.sim.disturbances`), each key overridable as a parameter
``disturbances.<key>`` (:mod:`mrnav_sim.sim.disturbance_params`).

Watchdog: a robot without commands for ``watchdog_timeout`` simulated
seconds is stopped (and no longer awaited in lockstep); it restarts when its
commands resume. Commands with NaN/inf values or another robot's frame are
rejected with a logged reason and the robot stops for that step.

Pause: with ``pause_at`` > 0 simulated time stops once when it reaches
``pause_at`` (the step's odometry is held back, ``/mrnav/sim_status`` says
``running: false`` at that step) until ``/mrnav/sim/start`` is called again;
the run then goes on exactly as without the pause. Tests use it to inject a
fault (kill a controller, send SIGINT) at a known step.

Services: ``/mrnav/sim/start`` (std_srvs/Trigger) starts simulated time when
``autostart`` is false (or resumes it after a pause), once every robot's ``wheel_cmd`` has a publisher and
its ``odom`` a subscriber
and every robot without a start yaw in the scenario has been faced along
its plan (otherwise it answers ``success: false`` naming the robots still
missing); ``/mrnav/sim/set_realtime`` (std_srvs/SetBool)
switches between realtime (true) and lockstep (false) pacing while running.

Run: ``python -m mrnav_sim.sim.sim_node --ros-args -p scenario:=config/paper_three_robots.yaml``
"""
from __future__ import annotations

import math
import sys
import time
from typing import Optional

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

from geometry_msgs.msg import TransformStamped
from mrnav_msgs.msg import FleetStep, FleetStepBatch, SimStatus, WheelVelocities
from nav_msgs.msg import Odometry, Path
from tf2_msgs.msg import TFMessage
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import SetBool, Trigger

from mrnav_sim.ros import topics
from mrnav_sim.sim.fleet import FleetSimulator
from mrnav_sim.ros.node_main import spin_node
from mrnav_sim.ros.quick_log import QuickLogger
from mrnav_sim.ros.subscriber_count import SubscriberCount
from mrnav_sim.ros.ros_conversions import quaternion_yaw, time_msg, time_seconds
from mrnav_sim.sim.disturbance_params import declare_disturbances
from mrnav_sim.ros.ros_params import declare_config
from mrnav_sim.model.scenario import Scenario, ScenarioError, load_scenario
from mrnav_sim.sim.sim_config import SimConfig

RESEND_PERIOD = 1.0
"""[s] of wall time between re-sends of a step's odometry to the robots the lockstep still waits for past
``command_deadline`` (``lockstep_wait_limit``): a controller that matched after the step went out gets it."""


class SimNode(Node):
    """Thin ROS adapter around :class:`mrnav_sim.sim.fleet.FleetSimulator` (see module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_node", **kwargs)
        self._quick_log = QuickLogger(self.get_logger())  # per-robot lines; rclpy's reads the caller's source (0.5 ms)
        if self.get_parameter("use_sim_time").value:
            # The simulator is the clock source; it must pace itself on the wall clock.
            self.get_logger().warn("use_sim_time is ignored by sim_node: it publishes /clock itself")
            self.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, False)])
        self.config = declare_config(self, SimConfig)
        if not self.config.scenario:
            raise ScenarioError("<parameter scenario>", ["parameter 'scenario' (path to the scenario YAML) is required"])
        self.scenario: Scenario = load_scenario(self.config.scenario)
        sc = self.scenario
        poses = np.array([[r.start[0], r.start[1], r.start_yaw or 0.0] for r in sc.robots])
        self.disturbances = declare_disturbances(self, sc.disturbances)
        self.fleet = FleetSimulator(sc.robot_names, poses, sc.robot, sc.sample_time, self.config.watchdog_timeout,
                                    self.disturbances)
        self.yaw_fixed = [r.start_yaw is not None for r in sc.robots]
        self.yaw_from_plan = [False] * len(sc.robots)
        n = len(sc.robots)
        self.pending = np.full((n, 2), np.nan)       # lockstep: commands for the current step
        self._unanswered = n  # live robots without a command for the current step at most (see _clear_pending)
        self._held = False  # parked_realtime: every command of the step is in (all zero), stepped on the realtime tick
        self.latest = np.full((n, 2), np.nan)        # realtime: latest command per robot
        self.running = False
        self.started = False  # simulated time has run (a pause or the end does not undo it)
        self.paused = False
        self._pause_pending = self.config.pause_at > 0
        self._pause_now = False  # a pause asked through /mrnav/sim/pause, taken at the next step
        self.realtime = self.config.mode == "realtime"
        self.wait_started = time.monotonic()
        self.resent = False
        self._resent_at = 0.0  # [s] time.monotonic() of the last re-send of a step's odometry
        self.finished = False
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_warn: dict[tuple, float] = {}

        # Per-step publishers keep topics.RECORD (2000) samples: what a reader that stalled (the launcher's bag
        # recorder on a loaded machine) has not acknowledged yet is repaired from there (depths 10 and 100 lost some).
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", topics.RECORD)
        self.status_pub = self.create_publisher(SimStatus, topics.SIM_STATUS, topics.STREAM)
        self.step_pub = self.create_publisher(FleetStep, topics.FLEET_STEP, topics.RECORD)
        self.steps_pub = self.create_publisher(FleetStepBatch, topics.FLEET_STEPS, topics.RECORD)
        self._steps_held: list[FleetStep] = []  # records for the next /mrnav/fleet_steps batch
        self.odom_pubs = []
        self.truth_pubs = []
        self._odom_msgs = []
        self._truth_msgs = []
        for name in sc.robot_names:
            for msgs in (self._odom_msgs, self._truth_msgs):
                odom = Odometry()
                odom.header.frame_id = topics.MAP_FRAME
                odom.child_frame_id = topics.base_frame(name)
                msgs.append(odom)
        for i, name in enumerate(sc.robot_names):
            self.odom_pubs.append(self.create_publisher(Odometry, f"/{name}/{topics.ODOM}", topics.RECORD))
            self.truth_pubs.append(self.create_publisher(Odometry, f"/{name}/{topics.GROUND_TRUTH}", topics.RECORD))
            self.create_subscription(WheelVelocities, f"/{name}/{topics.WHEEL_CMD}",
                                     lambda msg, i=i: self._on_command(i, msg), topics.STREAM)
            if not self.yaw_fixed[i] and self.config.initial_yaw_from_plan:
                self.create_subscription(Path, f"/{name}/{topics.PLAN}",
                                         lambda msg, i=i: self._on_plan(i, msg), topics.LATCHED)
        # ground_truth goes out only while someone listens; asked every step for every robot, so cached.
        self._truth_listeners = [SubscriberCount(pub) for pub in self.truth_pubs]
        # /tf: every robot's map -> <robot>/base_link (the pose /odom reports) in one message a step, while listened to
        self.tf_pub = self.create_publisher(TFMessage, topics.TF, topics.TF_QOS)
        self._tf_listeners = SubscriberCount(self.tf_pub)
        self._tf_msg = TFMessage(transforms=[TransformStamped(child_frame_id=topics.base_frame(name))
                                             for name in sc.robot_names])
        for tf in self._tf_msg.transforms:
            tf.header.frame_id = topics.MAP_FRAME
        self.create_service(Trigger, topics.SIM_START_SERVICE, self._on_start)
        self.create_service(SetBool, "/mrnav/sim/set_realtime", self._on_set_realtime)
        self.create_service(Trigger, topics.SIM_PAUSE_SERVICE, self._on_pause)
        self.idle_timer = self.create_timer(self.config.idle_period, self._on_idle, clock=self._wall)
        self.deadline_timer = self.create_timer(min(0.01, self.config.command_deadline / 5), self._on_deadline_check,
                                                clock=self._wall)
        self.realtime_timer = self.create_timer(sc.sample_time / self.config.realtime_factor, self._on_realtime_tick,
                                                clock=self._wall)
        self.get_logger().info(
            f"simulating {n} robot(s) of scenario '{sc.name}' ({', '.join(sc.robot_names)}), T = {sc.sample_time} s, "
            f"mode {self.config.mode}, {'autostart' if self.config.autostart else 'waiting for /mrnav/sim/start'}"
            + (f"; disturbances {self.disturbances.as_dict()}" if self.disturbances.active else ""))
        self._publish_state()
        if self.config.autostart:
            self._start()

    # ------------------------------------------------------------------ inputs
    def _on_plan(self, i: int, msg: Path) -> None:
        # Only before the start: a plan received later (a live goal, the next task, a re-plan while simulated time
        # is paused) starts where the robot stands, and the robot keeps the heading it has.
        if self.started or self.yaw_fixed[i] or not msg.poses:
            return
        yaw = quaternion_yaw(msg.poses[0].pose.orientation)
        if np.isfinite(yaw):
            self.fleet.set_yaw(i, yaw)
            self.yaw_from_plan[i] = True
            self._quick_log.info(f"{self.fleet.names[i]}: initial yaw {yaw:+.3f} rad taken from its plan")
            self._publish_state()

    def _warn_limited(self, key: tuple, text: str, period: float = 1.0) -> None:
        """Log ``text`` at most once per ``period`` wall seconds for each ``key`` (robot, kind)."""
        now = time.monotonic()
        if now - self._last_warn.get(key, -np.inf) >= period:
            self._last_warn[key] = now
            self._quick_log.warning(text)

    def _reject(self, i: int, kind: str, reason: str) -> None:
        self.fleet.rejected[i] += 1
        self._warn_limited((i, kind), f"{self.fleet.names[i]}: command rejected: {reason}; robot stops "
                                      f"(rejected {self.fleet.rejected[i]})")

    def _on_command(self, i: int, msg: WheelVelocities) -> None:
        name = self.fleet.names[i]
        frame = msg.header.frame_id
        if frame and frame != topics.base_frame(name):
            self._reject(i, "frame", f"frame_id '{frame}' is not {topics.base_frame(name)} (command of another robot?)")
            cmd = np.zeros(2)
        elif self.fleet.command_problem(msg.left, msg.right):
            self._reject(i, "value", self.fleet.command_problem(msg.left, msg.right))
            cmd = np.zeros(2)
        else:
            cmd = np.array([msg.left, msg.right])
        stamp = time_seconds(msg.header.stamp)
        if self.fleet.note_command(i, stamp):
            self._quick_log.info(f"{name}: commands resumed, watchdog released the robot")
        self.latest[i] = cmd
        if not self.running or self.realtime:
            return
        step = self.fleet.step_of(stamp)
        if step == self.fleet.k:
            if self.pending[i, 0] != self.pending[i, 0]:  # NaN: robot i's first command of this step
                self._unanswered -= 1
            self.pending[i] = cmd
            if self._unanswered <= 0:
                self._maybe_advance()
        elif step > self.fleet.k:
            self._warn_limited((i, "ahead"), f"{name}: command stamped {stamp:.3f} s is ahead of step "
                                             f"{self.fleet.k}; ignored")

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        missing = [n for n in self.fleet.names if self.count_publishers(f"/{n}/{topics.WHEEL_CMD}") == 0
                   or self.count_subscribers(f"/{n}/{topics.ODOM}") == 0]
        no_yaw = [n for i, n in enumerate(self.fleet.names)
                  if self.config.initial_yaw_from_plan and not self.yaw_fixed[i] and not self.yaw_from_plan[i]]
        if self.running:
            response.success, response.message = True, f"already running at t = {self.fleet.time:.1f} s"
        elif self.paused:
            self._resume()
            response.success, response.message = True, f"resumed at t = {self.fleet.time:.1f} s"
        elif missing or no_yaw:
            response.success = False
            response.message = "; ".join(
                ([f"no controller (wheel_cmd publisher and odom subscriber) discovered yet for: {', '.join(missing)}"] if missing else [])
                + ([f"no plan received yet to set the initial yaw of: {', '.join(no_yaw)}"] if no_yaw else []))
        else:
            self._start()
            response.success, response.message = True, "simulation started"
        return response

    def _on_pause(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Pause simulated time at the start of the next step (its odometry held back) until ``/mrnav/sim/start``;
        the planner uses it to re-plan at a known step in lockstep."""
        if not self.running:
            response.success, response.message = False, f"not running (t = {self.fleet.time:.1f} s)"
            return response
        self._pause_now = True
        response.success, response.message = True, f"pausing at step {self.fleet.k + 1}"
        if self._held:  # a parked step waiting for its tick: taken now, so that the pause does not wait for it
            self._advance()
        return response

    def _on_set_realtime(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.realtime = bool(request.data)
        self._clear_pending()
        response.success = True
        response.message = "realtime" if self.realtime else "lockstep"
        self.get_logger().info(f"pacing switched to {response.message}")
        if not self.realtime and self.running:
            self._publish_state()
        return response

    # ------------------------------------------------------------------ stepping
    def _start(self) -> None:
        self.running = self.started = True
        self.fleet.last_command_time[:] = self.fleet.time
        self._clear_pending()
        for listeners in self._truth_listeners:  # a ground_truth observer that just matched is seen at once
            listeners.refresh()
        self.get_logger().info("simulated time started")
        self._publish_state()

    def _pause(self, why: str = "pause_at") -> None:
        self._pause_pending = self._pause_pending and why != "pause_at"
        self.paused = True
        self.running = False
        self.get_logger().info(f"simulated time paused at t = {self.fleet.time:.3f} s (step {self.fleet.k}, "
                               f"{why}); call {topics.SIM_START_SERVICE} to resume")
        self._publish_status()

    def _resume(self) -> None:
        self.paused = False
        self.running = True
        self._clear_pending()
        self.get_logger().info(f"simulated time resumed at t = {self.fleet.time:.3f} s")
        self._publish_state()

    def _limit_reached(self) -> bool:
        limit = self.config.max_sim_time
        if limit > 0 and self.fleet.time >= limit - 1e-9:
            if not self.finished:
                self.finished = True
                self.get_logger().info(f"max_sim_time {limit} s reached; holding")
            return True
        return False

    def _clear_pending(self) -> None:
        """Forget the commands of the current step; count the live robots still to answer it.

        The count is a shortcut: each robot's first command of the step lowers it, and only at zero is the
        exact (vectorised) check of :meth:`_maybe_advance` made, about once per step instead of once per command
        (with 100 robots the per-command check was a tenth of the step). A robot the watchdog releases during
        the step was not counted, so the count reaches zero no later than the exact condition holds.
        """
        self.pending[:] = np.nan
        self._unanswered = int(np.count_nonzero(self.fleet.live()))
        self._held = False

    def _maybe_advance(self) -> None:
        live = self.fleet.live()
        if np.all(np.isfinite(self.pending[live])) and np.any(live):
            if self.config.parked_realtime and not np.any(self.pending[live]):
                self._held = True  # the fleet is parked: the realtime tick takes the step (_on_realtime_tick)
            else:
                self._advance()

    def _advance(self) -> None:
        if self._limit_reached():
            return
        missing = ~np.all(np.isfinite(self.pending), axis=1) & self.fleet.live()
        for i in np.flatnonzero(missing):
            self.fleet.missed[i] += 1
            self._warn_limited((i, "missed"), f"{self.fleet.names[i]}: no command for step {self.fleet.k} "
                                              f"(t = {self.fleet.time:.1f} s) within {self.config.command_deadline} s;"
                                              f" zero speed (missed {self.fleet.missed[i]})")
        self._step_fleet(self.pending)
        self._clear_pending()
        self._publish_state()

    def _step_fleet(self, commands: np.ndarray) -> None:
        """Advance the fleet one step with ``commands`` (NaN rows: none) and publish the step record."""
        fleet = self.fleet
        record = FleetStep()
        record.header.stamp = time_msg(fleet.time)
        record.header.frame_id = topics.MAP_FRAME
        record.step = fleet.k
        record.robot_names = list(fleet.names)
        record.x = fleet.state[:, 0].tolist()
        record.y = fleet.state[:, 1].tolist()
        record.yaw = fleet.state[:, 2].tolist()
        record.odom_x = fleet.estimate[:, 0].tolist()
        record.odom_y = fleet.estimate[:, 1].tolist()
        record.odom_yaw = fleet.estimate[:, 2].tolist()
        record.left_cmd = commands[:, 0].tolist()
        record.right_cmd = commands[:, 1].tolist()
        was_live = fleet.live()
        report = fleet.advance(commands)
        for i in np.flatnonzero(was_live & ~fleet.live()):
            self._quick_log.warning(f"{fleet.names[i]}: no command for {self.config.watchdog_timeout} s of "
                                   f"simulated time; watchdog stopped the robot")
        record.left_applied = report.applied[:, 0].tolist()
        record.right_applied = report.applied[:, 1].tolist()
        # Each record goes out only to whom listens (asked every step, uncached: no record is lost to a stale count;
        # two queries cost about 10 us, a FleetStep publish 0.1 to 0.2 ms).
        if self.step_pub.get_subscription_count():
            self.step_pub.publish(record)
        if self.steps_pub.get_subscription_count():
            self._steps_held.append(record)

    def _still_waiting_for_live_controllers(self, waited: float) -> bool:
        """Past the deadline: True while a silent robot's controller is still on the graph and the wait is below
        ``lockstep_wait_limit`` (a slow controller is waited for; a vanished one is not: once only those are
        left silent, the step goes on and they miss it)."""
        limit = self.config.lockstep_wait_limit
        if limit <= 0 or waited > limit:
            return False
        silent = np.flatnonzero(~np.all(np.isfinite(self.pending), axis=1) & self.fleet.live())
        names = [self.fleet.names[i] for i in silent
                 if self.count_publishers(f"/{self.fleet.names[i]}/{topics.WHEEL_CMD}") > 0]
        if not names:
            return False
        self._warn_limited(("wait",), f"waiting {waited:.1f} s for the command of {', '.join(names)} for step "
                                      f"{self.fleet.k} (controller still on the graph; up to {limit:g} s)", 2.0)
        return True

    def _on_deadline_check(self) -> None:
        if self.running and not self.realtime and not self.finished and not self._held:
            waited = time.monotonic() - self.wait_started
            if waited > self.config.command_deadline and not self._still_waiting_for_live_controllers(waited):
                self._advance()
            elif (not self.resent and waited > 0.2 * self.config.command_deadline) or \
                    (waited > self.config.command_deadline and time.monotonic() - self._resent_at >= RESEND_PERIOD):
                # Send the step's odometry once more to the robots that have not answered (a sample lost
                # to a just-matched connection); controllers answer a repeated stamp with the same command. Past
                # the deadline, while a silent robot's controller is waited for, once a RESEND_PERIOD: a controller
                # that matched after the first re-send (started a moment after simulated time) gets the step too
                self.resent = True
                self._resent_at = time.monotonic()
                waiting = ~np.all(np.isfinite(self.pending), axis=1) & self.fleet.live()
                if np.any(waiting):
                    self._publish_state(republish=True, only=waiting)

    def _on_realtime_tick(self) -> None:
        if self._held and self.running and not self.realtime:  # lockstep, parked: one step per tick
            self._advance()
            return
        if not (self.running and self.realtime) or self._limit_reached():
            return
        self._step_fleet(self.latest)
        self._publish_state()

    def _on_idle(self) -> None:
        if not self.running or self.finished:
            self._publish_state(republish=True)

    # ------------------------------------------------------------------ outputs
    def _publish_state(self, republish: bool = False, only: Optional[np.ndarray] = None) -> None:
        """Publish /clock and the odometry of the current step (``only``: a mask of robots to send it to).

        Before the start only /clock and the status go out: a controller must never see a step-0 odometry
        before simulated time runs (its initial yaw may still change), so that its first command is the
        same in every run.
        """
        fleet = self.fleet
        if (self._pause_pending and self.running and not republish
                and fleet.time >= self.config.pause_at - 0.5 * fleet.dt):
            self._pause()
        elif self._pause_now and self.running and not republish:
            self._pause_now = False
            self._pause("asked through " + topics.SIM_PAUSE_SERVICE)
        stamp = time_msg(fleet.time)
        self.clock_pub.publish(ClockMsg(clock=stamp))
        if self.running:
            v, omega = fleet.velocities()
            v, omega, estimate = v.tolist(), omega.tolist(), fleet.estimate.tolist()
            variance = fleet.pose_variance()  # None: exact odometry, the covariances stay 0
            variance = None if variance is None else variance.tolist()
            twist_variance = fleet.twist_variance()  # None: no wheel noise, the encoders' twist is the motion
            twist_variance = None if twist_variance is None else twist_variance.tolist()
            for i, odom in enumerate(self._odom_msgs):
                if only is not None and not only[i]:
                    continue
                # One message object per robot, refilled each step (building an Odometry costs ~0.1 ms).
                self._fill(odom, stamp, estimate[i], v[i], omega[i])
                if variance is not None:
                    self._fill_covariance(odom, variance[i])
                if twist_variance is not None:
                    self._fill_twist_covariance(odom, twist_variance[i])
                self.odom_pubs[i].publish(odom)
                if not republish and self._truth_listeners[i].count():
                    truth = self._fill(self._truth_msgs[i], stamp, fleet.state[i].tolist(), v[i], omega[i])
                    self.truth_pubs[i].publish(truth)
            if not republish and only is None and self._tf_listeners.count():
                self.tf_pub.publish(self._transforms(stamp, estimate))
        if not republish:
            self.wait_started = time.monotonic()
            self.resent = False
        if republish or fleet.k % self.config.status_every == 0:
            self._publish_status()

    def _transforms(self, stamp, poses: list) -> TFMessage:
        """``/tf``'s message: map -> <robot>/base_link of every robot at ``poses`` ``[[x, y, yaw], ...]`` [m, m, rad]
        (refilled in place)."""
        for tf, (x, y, yaw) in zip(self._tf_msg.transforms, poses):
            tf.header.stamp = stamp
            tf.transform.translation.x = x
            tf.transform.translation.y = y
            q = tf.transform.rotation
            q.z = math.sin(0.5 * yaw)
            q.w = math.cos(0.5 * yaw)
        return self._tf_msg

    @staticmethod
    def _fill_covariance(odom: Odometry, variance: list) -> None:
        """Write the pose variances ``[x, y, yaw]`` [m^2, m^2, rad^2] of the odometry model into the diagonal of
        ``pose.covariance`` (row-major 6 x 6 over x, y, z, roll, pitch, yaw; z, roll and pitch are exact, 0)."""
        cov = odom.pose.covariance
        cov[0], cov[7], cov[35] = variance

    @staticmethod
    def _fill_twist_covariance(odom: Odometry, variance: list) -> None:
        """Write the variances ``[v, omega]`` [(m/s)^2, (rad/s)^2] of the encoders' twist into the diagonal of
        ``twist.covariance`` (indices 0 and 35; the other components are exact for a differential drive, 0)."""
        cov = odom.twist.covariance
        cov[0], cov[35] = variance

    @staticmethod
    def _fill(odom: Odometry, stamp, pose: list, v: float, omega: float) -> Odometry:
        """Write a pose ``[x, y, yaw]`` [m, m, rad] and twist [m/s, rad/s] into a reused Odometry message.

        The orientation is written in place (a yaw about +z, as
        :func:`mrnav_sim.ros.ros_conversions.yaw_quaternion`; x and y stay 0).
        """
        odom.header.stamp = stamp
        x, y, yaw = pose
        pose_msg = odom.pose.pose
        pose_msg.position.x = x
        pose_msg.position.y = y
        q = pose_msg.orientation
        q.z = math.sin(0.5 * yaw)
        q.w = math.cos(0.5 * yaw)
        odom.twist.twist.linear.x = v
        odom.twist.twist.angular.z = omega
        return odom

    def _publish_status(self) -> None:
        """Publish the step records held for ``/mrnav/fleet_steps`` (if any), then ``/mrnav/sim_status``."""
        if self._steps_held:
            self.steps_pub.publish(FleetStepBatch(steps=self._steps_held))
            self._steps_held = []
        fleet = self.fleet
        msg = SimStatus()
        msg.header.stamp = time_msg(fleet.time)
        msg.step = fleet.k
        msg.sample_time = fleet.dt
        msg.mode = "realtime" if self.realtime else "lockstep"
        msg.running = self.running and not self.finished
        msg.robot_names = list(fleet.names)
        msg.missed_deadlines = [int(x) for x in fleet.missed]
        msg.saturated_steps = [int(x) for x in fleet.saturated]
        msg.rejected_commands = [int(x) for x in fleet.rejected]
        msg.watchdog_stopped = [bool(x) for x in ~fleet.live()]
        self.status_pub.publish(msg)


def main(args: Optional[list[str]] = None) -> int:
    """Console entry point; returns the process exit code (0 on SIGINT/SIGTERM, 2 for a bad scenario)."""
    return spin_node(SimNode, "sim_node", args, fatal=(ScenarioError, ValueError),
                     on_exit=lambda node: node._publish_status())


if __name__ == "__main__":
    sys.exit(main())
