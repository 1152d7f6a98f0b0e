"""The planner node's live part: goals at run time, re-planning, stopped robots (a thin ROS adapter).

The logic is in :mod:`mrnav_planner.live` (pure); this module turns messages into its calls and its
tracks into ``/<robot>/plan`` messages.

Per robot (fully qualified names):

* action server ``/<robot>/navigate_to_pose`` (mrnav_msgs/action/NavigateToPose): every goal is
  accepted, then checked (frame ``map``, a finite orientation, :func:`mrnav_planner.live.goal_check.goal_problem`,
  a path exists); a refused one ends at once with code REJECTED and the reason, and nothing moves. A goal
  for a busy robot ends the older one (ABORTED, "preempted by a newer goal"). Feedback as soon as
  the goal is planned, then once per simulated second; REACHED once the controller reports GOAL_REACHED on the new plan; a cancel
  publishes a smooth stop where the robot is (it then holds there) and ends with CANCELED once the stop is
  over (its final pose is where the robot holds).
* subscription ``/<robot>/goal_pose`` (geometry_msgs/PoseStamped, RViz "2D Goal Pose"): the same goal
  without feedback or result. A publisher on ``/<name>/goal_pose`` for a name that is no robot of the scenario
  is said once in the log (its goals would go nowhere without a word: no result comes back on a topic).
* subscriptions ``/mrnav/fleet_step`` (where every robot is, one message per step),
  ``/<robot>/controller_status`` and ``/mrnav/sim_status``: a robot whose controller is in FAULT or that the simulator's watchdog holds
  is *stopped*: its goal is aborted, it becomes a static obstacle where it stands, and every robot
  whose plan comes within the separation of it is re-planned to its goal around it. When a
  replacement controller reports WAITING_FOR_PLAN (or the watchdog releases the robot), the robot
  is plannable again from its actual pose (the simulator's fleet step, not an estimate): no longer an
  obstacle, it is re-planned from there to where it was going (its controller starts afresh on it).

Timing: a re-planned reference takes over at a switch time ``lead`` seconds of simulated time ahead
of now. In lockstep the planner first pauses simulated time (``/mrnav/sim/pause``) so that the
switch time is known exactly and the plan is out before the next step; it resumes it afterwards
(``/mrnav/sim/start``). Requests are served in arrival order by one steady-clock timer, so two goals
at the same moment are planned one after the other, the second against the first's new plan.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.task import Future
from std_srvs.srv import Trigger

from mrnav_msgs.action import NavigateToPose
from mrnav_msgs.msg import ControllerStatus, FleetStep, SimStatus

from mrnav_sim.model.goal_point import point_text
from mrnav_sim.model.scenario import Scenario
from mrnav_sim.ros import topics
from mrnav_sim.ros.ros_conversions import time_msg, time_seconds

from mrnav_planner.config import PlannerConfig
from mrnav_planner.live.fleet_table import FleetTable, Track, parked_track
from mrnav_planner.live.goal_check import goal_problem, goal_yaw, orientation_problem
from mrnav_planner.live.replan import LivePlanner, switch_time
from mrnav_planner.planner import PlanningError, Plan

REACHED, REJECTED, CANCELED, ABORTED = (NavigateToPose.Result.REACHED, NavigateToPose.Result.REJECTED,
                                        NavigateToPose.Result.CANCELED, NavigateToPose.Result.ABORTED)
PAUSE_RETRY_S = 10.0  # [s] wall clock before a pause request counts as lost (a busy shared machine is slow)
LOCKSTEP_LEAD = 0.3  # [s] of simulated time from the paused step to the switch (the plan is out before it)
REALTIME_LEAD = 0.5  # [s] in realtime, plus the measured planning time
FEEDBACK_PERIOD = 1.0  # [s] of simulated time
REACHED_DISTANCE = 0.05  # [m] the controller's GOAL_REACHED counts for a goal this close to the robot
STREAMED_S = 2.0
"""[s] of simulated time: a goal accepted this soon after the robot's previous one counts as streamed (a followed
target): it is planned to keep the robot moving (:meth:`LivePlanner.replan`'s ``keep_moving``)."""
PLAN_HISTORY_S = 5.0
"""[s] of simulated time before now that a re-plan still carries (the reference the robot just drove)."""
# [s] of simulated time before the plan that holds a replacement controller's robot starts: until then the controller
# reports HOLDING (not GOAL_REACHED, which the launcher would count as the robot's arrival); it is replaced by the
# robot's new plan as soon as the controller reports it taken
REPLACEMENT_HOLD_S = 3600.0
NOBODY_CHECK_PERIOD = 2.0  # [s] of wall time between two looks for goal_pose publishers of no robot


@dataclass
class _Goal:
    """One goal of one robot (from the action, ``handle`` set, or from goal_pose)."""

    robot: str
    xy: tuple
    yaw: Optional[float]
    handle: object = None
    future: Future = field(default_factory=Future)
    accepted_wall: float = field(default_factory=time.monotonic)
    accepted_sim: float = 0.0
    switch_s: float = math.inf
    arrival_s: float = math.inf
    last_feedback: float = -math.inf
    planned_wall: Optional[float] = None
    stop_end_s: float = math.inf  # canceled: when its smooth stop ends [s of simulated time] (then CANCELED)


def _same_goal(old: Optional[_Goal], new: _Goal) -> bool:
    """Whether ``new`` is the goal ``old`` is driving to, exactly (the same point [m] and yaw [rad], or both without
    one), and ``old`` is neither canceled nor stopping: then the robot's plan stays as it is (a re-plan would start
    with a smooth stop along it: a goal sent twice stopped the robot for about a second and drove it on)."""
    if old is None or math.isfinite(old.stop_end_s) or (old.handle is not None and old.handle.is_cancel_requested):
        return False
    if math.dist(old.xy, new.xy) > 1e-9 or (old.yaw is None) != (new.yaw is None):
        return False
    return old.yaw is None or abs(math.remainder(old.yaw - new.yaw, 2.0 * math.pi)) <= 1e-9


def _yaw_of(pose) -> Optional[float]:
    """The goal heading [rad] of a pose's orientation, None for all zero (:func:`goal_yaw`)."""
    q = pose.orientation
    return goal_yaw(q.x, q.y, q.z, q.w)


class GoalServer:
    """The live fleet of :class:`mrnav_planner.planner_node.PlannerNode` (see the module docstring)."""

    def __init__(self, node, scenario: Scenario, plan: Plan, config: PlannerConfig, seed: int, path_message) -> None:
        self.node = node
        self.scn = scenario
        self.dt = scenario.sample_time
        self.live = LivePlanner(scenario, config, seed)
        self.table = FleetTable({r.name: Track(np.asarray(r.reference.t, float), r.reference.xy,
                                               np.asarray(r.reference.yaw, float)) for r in plan.robots})
        self.destination = {r.name: tuple(r.reference.xy[-1]) for r in plan.robots}
        self.path_message = path_message
        self.plan_pubs = {}
        self.active: dict = {}
        self.pose: dict = {}
        self.odom_t: dict = {}
        self.state: dict = {}
        self.sim: Optional[SimStatus] = None
        self.queue: list = []
        self._we_paused = False
        self._in_tick = False
        self._pause_asked: Optional[float] = None
        self.planning_seconds: list = []  # wall time of each re-plan [s]
        self.stopped_why: dict = {}
        self.awaiting_release: set = set()  # stopped robots held for a replacement controller (WAITING_FOR_PLAN)
        self.unconfirmed: set = set()  # released robots the simulator has not reported moving again yet
        self.servers = []
        for name in scenario.robot_names:
            self.node.create_subscription(ControllerStatus, f"/{name}/{topics.CONTROLLER_STATUS}",
                                          lambda m, n=name: self._on_status(n, m), topics.LATCHED)
            self.node.create_subscription(PoseStamped, f"/{name}/{topics.GOAL_POSE}",
                                          lambda m, n=name: self._on_goal_pose(n, m), 10)
            self.servers.append(ActionServer(
                self.node, NavigateToPose, f"/{name}/{topics.NAVIGATE_ACTION}",
                execute_callback=self._executor_for(name),
                goal_callback=lambda _req: GoalResponse.ACCEPT,
                cancel_callback=lambda _h: CancelResponse.ACCEPT))
        # where the robots are: the simulator's one record per step (not N odometry streams: fewer callbacks)
        self.node.create_subscription(FleetStep, topics.FLEET_STEP, self._on_fleet_step, topics.RECORD)
        self.node.create_subscription(SimStatus, topics.SIM_STATUS, self._on_sim_status, topics.STREAM)
        self.pause_client = self.node.create_client(Trigger, topics.SIM_PAUSE_SERVICE)
        self.start_client = self.node.create_client(Trigger, topics.SIM_START_SERVICE)
        self.timer = self.node.create_timer(0.01, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._nobody_said: set = set()  # goal_pose topics of no robot whose publisher was said
        self.nobody_timer = self.node.create_timer(NOBODY_CHECK_PERIOD, self._say_goals_to_nobody,
                                                   clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _say_goals_to_nobody(self) -> None:
        """Warn once per topic of a publisher on ``/<name>/goal_pose`` where ``name`` is no robot of the scenario."""
        robots = set(self.scn.robot_names)
        for topic, _types in self.node.get_topic_names_and_types():
            parts = topic.split("/")
            if len(parts) != 3 or parts[0] or parts[2] != topics.GOAL_POSE or parts[1] in robots \
                    or topic in self._nobody_said or not self.node.count_publishers(topic):
                continue
            self._nobody_said.add(topic)
            self.node.get_logger().warning(
                f"a publisher on {topic}: no robot {parts[1]!r} in scenario {self.scn.name!r}, so its goals go nowhere "
                f"(robots: {', '.join(self.scn.robot_names)})")

    def add_publisher(self, name: str, pub) -> None:
        self.plan_pubs[name] = pub

    # ---------------------------------------------------------------- inputs
    @property
    def now(self) -> float:
        """Simulated time [s] of the step the simulator stands at (the latest odometry, or the paused step)."""
        t = max(self.odom_t.values(), default=0.0)
        if self.sim is not None:
            t = max(t, float(self.sim.step) * self.dt)
        return t

    def _on_fleet_step(self, msg: FleetStep) -> None:
        t = float(msg.step) * self.dt
        for i, name in enumerate(msg.robot_names):
            if name in self.table.tracks:
                self._on_pose(name, t, np.array([msg.x[i], msg.y[i], msg.yaw[i]]))

    def _on_pose(self, name: str, t: float, pose: np.ndarray) -> None:
        self.pose[name], self.odom_t[name] = pose, t
        g = self.active.get(name)
        if g is not None and t >= g.stop_end_s - 1e-9:  # a canceled goal's stop is over: it holds here
            self._finish(g, CANCELED, "the robot stopped where it was and holds")  # (the code names it canceled)
            return
        if g is not None and t - g.last_feedback >= FEEDBACK_PERIOD - 1e-9:
            self._feedback(g)

    def _feedback(self, g: _Goal) -> None:
        """Send an action goal its feedback from the robot's latest pose (goal_pose goals have no handle)."""
        if g.handle is None or g.robot not in self.pose:
            return
        t = self.odom_t[g.robot]
        g.last_feedback = t
        fb = NavigateToPose.Feedback()
        fb.current_pose = self._pose_msg(g.robot)
        fb.distance_remaining = float(math.dist(self.pose[g.robot][:2], g.xy))
        # -1: not known (no plan yet, or a cancel asked whose stop is not planned yet: the old arrival is no answer)
        stopping_unplanned = g.handle.is_cancel_requested and not math.isfinite(g.stop_end_s)
        fb.estimated_time_remaining = float(max(g.arrival_s - t, 0.0)) \
            if math.isfinite(g.arrival_s) and not stopping_unplanned else -1.0
        fb.navigation_time = float(max(t - g.accepted_sim, 0.0))
        fb.controller_state = int(self.state.get(g.robot, 0))
        fb.stopping = bool(g.handle.is_cancel_requested or math.isfinite(g.stop_end_s))
        g.handle.publish_feedback(fb)

    def _on_status(self, name: str, msg: ControllerStatus) -> None:
        self.state[name] = int(msg.state)
        if msg.state == ControllerStatus.FAULT and name not in self.table.stopped:
            self._request(("stopped", name, f"its controller is in FAULT: {msg.message}"))
        elif msg.state == ControllerStatus.WAITING_FOR_PLAN and name in self.table.stopped \
                and name not in self.awaiting_release:
            # a controller that reports WAITING_FOR_PLAN has just started: a replacement for the stopped robot. Its
            # first plan holds the robot where it stands (not the latched plan it would resume); once it reports
            # that plan taken, its plan subscription works and the robot is re-planned from its actual pose
            self._hold_for_replacement(name)
        elif (msg.state != ControllerStatus.WAITING_FOR_PLAN and name in self.awaiting_release
              and name in self.table.stopped and not self._queued("released", name)):
            self._request(("released", name, "a replacement controller reports ready"))
        g = self.active.get(name)
        if (g is not None and msg.state == ControllerStatus.GOAL_REACHED and not math.isfinite(g.stop_end_s)
                and time_seconds(msg.header.stamp) >= g.arrival_s - 1e-6 and name in self.pose
                and math.dist(self.pose[name][:2], g.xy) <= REACHED_DISTANCE):
            self._finish(g, REACHED, "")

    def _on_sim_status(self, msg: SimStatus) -> None:
        self.sim = msg
        if self.queue and self._we_paused and not msg.running:
            self._tick()  # the pause asked for has come: plan now
        for name, stopped in zip(msg.robot_names, msg.watchdog_stopped):
            if name not in self.table.tracks:
                continue
            if not stopped:
                self.unconfirmed.discard(name)
            if (stopped and name not in self.table.stopped and name not in self.unconfirmed
                    and not self._queued("stopped", name)):
                self._request(("stopped", name, "the simulator's watchdog stopped it (no commands)"))
            elif (not stopped and name in self.table.stopped
                  and self.state.get(name) not in (ControllerStatus.FAULT, ControllerStatus.WAITING_FOR_PLAN)
                  and not self._queued("released", name)):
                self._request(("released", name, "commands resumed (the watchdog released it)"))

    def _hold_for_replacement(self, name: str) -> None:
        """Publish a plan that holds stopped robot ``name`` where the simulator has it (for its new controller)."""
        self.awaiting_release.add(name)
        if name not in self.pose:
            return
        x, y, yaw = (float(v) for v in self.pose[name])
        hold = parked_track((x, y), self.now + REPLACEMENT_HOLD_S, yaw)
        self.plan_pubs[name].publish(self.path_message(hold, self.scn.robot, self.dt, stamp=self.now))
        self.node.get_logger().info(f"{name}: a new controller reports WAITING_FOR_PLAN: holding it at "
                                    f"({x:.3f}, {y:.3f}) m until it is re-planned from there")

    def _queued(self, kind: str, name: str) -> bool:
        return any(r[0] == kind and r[1] == name for r in self.queue)

    def _on_goal_pose(self, name: str, msg: PoseStamped) -> None:
        g = _Goal(name, (msg.pose.position.x, msg.pose.position.y), _yaw_of(msg.pose), accepted_sim=self.now)
        problem = self._check(name, msg.header.frame_id, g.xy, msg.pose.orientation)
        if problem:
            self.node.get_logger().warning(f"{name}: goal_pose refused: {problem}")
            return
        self._request(("goal", name, g))

    def _executor_for(self, name: str):
        async def execute(handle):  # a coroutine function: rclpy awaits it (a lambda's coroutine it would not)
            return await self._execute(name, handle)

        return execute

    async def _execute(self, name: str, handle):
        pose = handle.request.pose
        g = _Goal(name, (pose.pose.position.x, pose.pose.position.y), _yaw_of(pose.pose), handle=handle,
                  accepted_sim=self.now)
        problem = self._check(name, pose.header.frame_id, g.xy, pose.pose.orientation)
        if problem:
            self._finish(g, REJECTED, problem)
        else:
            self._request(("goal", name, g))
        result = await g.future
        if result.code == REACHED:
            handle.succeed()
        elif result.code == CANCELED and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return result

    def _check(self, name: str, frame: str, xy, orientation=None) -> Optional[str]:
        """Why robot ``name`` cannot take a goal at ``xy`` [m] in ``frame`` with ``orientation`` (a quaternion
        message; not checked when None), or None."""
        if frame and frame != topics.MAP_FRAME:
            return f"goal frame is {frame!r}, expected {topics.MAP_FRAME!r}"
        q = orientation
        if q is not None and orientation_problem(q.x, q.y, q.z, q.w):
            return orientation_problem(q.x, q.y, q.z, q.w)
        if name in self.table.stopped:
            return f"robot {name} is stopped ({self.stopped_why.get(name, '')}): it cannot take goals"
        # a robot whose goal's cancel is not served yet will stop short of its destination: checked against where it
        # stops once the cancel is served (cancels are served before goals), not against where it was going
        canceling = self._cancels_pending()
        parked = {n: p for n, p in self.table.parked_at(name).items() if n not in canceling}
        return goal_problem(self.scn, name, xy, parked)

    def _cancels_pending(self) -> set:
        """The robots whose active goal's client asked to cancel it, the cancel not yet served (no stop planned)."""
        return {g.robot for g in self.active.values()
                if g.handle is not None and g.handle.is_cancel_requested and not math.isfinite(g.stop_end_s)}

    def _request(self, item: tuple) -> None:
        """Queue a request and serve it at once if it can be (a timer tick also waits behind a busy executor)."""
        self.queue.append(item)
        self._tick()

    # ---------------------------------------------------------------- serving
    def _lockstep_running(self) -> bool:
        return self.sim is not None and self.sim.running and self.sim.mode == "lockstep"

    def _tick(self) -> None:
        if self._in_tick:  # a request queued while serving: served by the loop below
            return
        self._in_tick = True
        try:
            self._serve_queue()
        finally:
            self._in_tick = False

    def _serve_queue(self) -> None:
        # cancels first, before the goals queued with them: a goal sent just after another robot's cancel is checked
        # against where that robot stops, not refused against its old destination
        cancels = [("cancel", name, self.active[name]) for name in sorted(self._cancels_pending())
                   if not self._queued("cancel", name)]
        self.queue[:0] = cancels
        if not self.queue:
            return
        if self._lockstep_running():
            # ask for a pause (again when no pause came within PAUSE_RETRY_S: the request got lost); whoever
            # serves the queue once the simulator stands still resumes it, however the wait ended
            if ((self._pause_asked is None or time.monotonic() - self._pause_asked > PAUSE_RETRY_S)
                    and self.pause_client.service_is_ready()):
                self._pause_asked = time.monotonic()
                self._we_paused = True
                self.pause_client.call_async(Trigger.Request())
            return  # wait for the simulator to stand still (sim_status running: false)
        self._pause_asked = None
        lockstep = self.sim is not None and self.sim.mode == "lockstep"
        lead = LOCKSTEP_LEAD if lockstep else REALTIME_LEAD + 2.0 * max(self.planning_seconds[-5:], default=0.1)
        while self.queue:
            item = self.queue.pop(0)
            t_s = switch_time(self.now, self.dt, lead)
            try:
                getattr(self, f"_serve_{item[0]}")(item, t_s)
            except Exception as exc:  # noqa: BLE001 - a request never brings the planner down
                self.node.get_logger().error(f"{item[0]} request for {item[1]} failed: {exc!r}")
                if item[0] == "goal":  # ended, not left pending: its client (mrnav-goal) would wait for ever
                    self._finish(item[2], ABORTED, f"planning the goal failed: {exc!r}")
        if self._we_paused:
            self._we_paused = False
            self.start_client.call_async(Trigger.Request())

    def _publish(self, name: str, track: Track, note: str) -> None:
        # without the past beyond PLAN_HISTORY_S: a plan kept every sample since t = 0 (8224 poses after 80 goals,
        # and each goal took longer to plan and to take); the controllers take over on the samples both plans have
        track = track.since(self.now - PLAN_HISTORY_S)
        self.table.tracks[name] = track
        self.destination[name] = tuple(track.xy[-1])
        self.plan_pubs[name].publish(self.path_message(track, self.scn.robot, self.dt, stamp=self.now))
        self.node.get_logger().info(f"{name}: new plan, {note}")

    def _serve_goal(self, item: tuple, t_s: float) -> None:
        _, name, g = item
        problem = self._check(name, topics.MAP_FRAME, g.xy)
        if problem:
            self._finish(g, REJECTED, problem)
            return
        old = self.active.get(name)
        if _same_goal(old, g):  # sent again (a second click, a fleet manager's resend): the robot drives on
            self._end_preempted(old)
            g.switch_s, g.arrival_s, g.planned_wall = old.switch_s, old.arrival_s, time.monotonic()
            self.active[name] = g
            self.node.get_logger().info(f"{name}: the same goal {point_text(*g.xy, decimals=2)} again: its plan "
                                        f"kept, arrival {g.arrival_s:.1f} s")
            self._feedback(g)
            return
        # a goal that comes soon after the robot's last one (a followed target): every re-plan from a smooth stop kept
        # the robot standing, so it drives on along its plan where it can
        streamed = old is not None and g.accepted_sim - old.accepted_sim < STREAMED_S
        try:
            got = self.live.replan(self.table, name, g.xy, t_s, self._yaw(name), g.yaw, keep_moving=streamed)
        except PlanningError as exc:
            self._finish(g, REJECTED, f"unreachable: {exc.reason}")
            return
        old = self.active.get(name)
        if old is not None:
            self._end_preempted(old)
        self.planning_seconds.append(got.seconds)
        g.switch_s, g.arrival_s, g.planned_wall = got.switch_s, got.arrival_s, time.monotonic()
        self.active[name] = g
        self._publish(name, got.track, f"goal ({g.xy[0]:.2f}, {g.xy[1]:.2f}) from {got.switch_s:.2f} s, arrival "
                                       f"{got.arrival_s:.1f} s, planned in {1000 * got.seconds:.0f} ms"
                                       + (f" ({'; '.join(got.notes)})" if got.notes else ""))
        # the first feedback says "planned" at once (mrnav-goal --no-wait waits for it), not at the next pose
        self._feedback(g)

    def _end_preempted(self, old: _Goal) -> None:
        """End ``old``, replaced by a newer goal for its robot: CANCELED where its client had asked to cancel it
        (that cancel, queued when the queue was next served, came behind the newer goal), else ABORTED
        ("preempted by a newer goal")."""
        if old.handle is not None and old.handle.is_cancel_requested:
            self._finish(old, CANCELED, "canceled by the client; a newer goal came "
                         + ("during its stop" if math.isfinite(old.stop_end_s) else "before its stop began"))
        else:
            self._finish(old, ABORTED, "preempted by a newer goal")

    def _serve_cancel(self, item: tuple, t_s: float) -> None:
        _, name, g = item
        if self.active.get(name) is not g:
            return
        stop = self.live.stop(self.table, name, t_s)
        self._publish(name, stop, f"canceled: stopping smoothly from {t_s:.2f} s")
        # CANCELED once the stop is over (as Nav2 ends a canceled goal): its final_pose is where the robot holds
        g.stop_end_s = g.arrival_s = max(stop.end, t_s)
        # the others were planned against its motion to the goal: those its stop (and where it holds) now runs
        # into are planned again around it
        self._replan_around(name, self.live.in_the_way(self.table, name, t_s), t_s, f"the canceled {name}")

    def _serve_stopped(self, item: tuple, t_s: float) -> None:
        _, name, why = item
        if name in self.table.stopped:
            return
        where = tuple(self.pose[name][:2]) if name in self.pose else tuple(self.table.tracks[name].position(self.now))
        self.table.stop(name, where, self.now)
        self.stopped_why[name] = why
        self.node.get_logger().warning(f"{name} stopped at ({where[0]:.2f}, {where[1]:.2f}) m: {why}; a static "
                                       "obstacle for the others")
        g = self.active.get(name)
        if g is not None:
            self._finish(g, ABORTED, f"robot stopped: {why}")
        self._replan_around(name, self.live.affected(self.table, where, t_s), t_s, f"the stopped {name}")

    def _replan_around(self, name: str, others: list, t_s: float, what: str) -> None:
        """Plan each robot of ``others`` again to its destination from ``t_s`` [s], around ``name``'s changed track
        (``what`` names it in the log). One that no timing keeps clear stops smoothly instead; where that stop
        runs into a moving robot, that one is planned again in turn (each robot stops at most once)."""
        todo, halted = list(others), {name}
        while todo:
            other = todo.pop(0)
            goal = self.destination[other]
            try:
                yaw = self.active[other].yaw if other in self.active else None
                got = self.live.replan(self.table, other, goal, t_s, self._yaw(other), yaw)
            except PlanningError as exc:
                self._publish(other, self.live.stop(self.table, other, t_s),
                              f"stopping: no way around {what}: {exc.reason}")
                if other in self.active:
                    self._finish(self.active[other], ABORTED, f"no way around {what}: {exc.reason}")
                halted.add(other)
                todo += [n for n in self.live.in_the_way(self.table, other, t_s) if n not in todo and n not in halted]
                continue
            self.planning_seconds.append(got.seconds)
            if other in self.active:
                self.active[other].arrival_s = got.arrival_s
            self._publish(other, got.track, f"re-planned around {what}, switch at {got.switch_s:.2f} s, "
                                            f"arrival {got.arrival_s:.1f} s ({1000 * got.seconds:.0f} ms)")

    def _serve_released(self, item: tuple, t_s: float) -> None:
        _, name, why = item
        self.awaiting_release.discard(name)
        if name not in self.table.stopped:
            return
        self.unconfirmed.add(name)  # the watchdog flag may say stopped until the controller's next command
        # Exact, not estimated: the robot stands where the simulator's latest fleet step has it (pose and heading),
        # and is planned from there to where it was going, with a new plan (its controller starts afresh on it)
        pose = self.pose.get(name)
        if pose is None:
            pose = np.array([*self.table.stopped[name], math.nan])
        self.table.release(name, pose if math.isfinite(pose[2]) else pose[:2], self.now)
        self.stopped_why.pop(name, None)
        x, y, yaw = (float(v) for v in pose)
        self.node.get_logger().info(f"{name}: {why}; plannable again from its actual pose ({x:.3f}, {y:.3f}) m, "
                                    f"{yaw:.3f} rad")
        goal = self.destination[name]
        if math.dist((x, y), goal) <= REACHED_DISTANCE:
            self._publish(name, self.table.tracks[name], "holding where it stands (at its destination)")
            return
        try:
            got = self.live.replan(self.table, name, goal, t_s, yaw if math.isfinite(yaw) else None)
        except PlanningError as exc:
            self._publish(name, self.table.tracks[name], f"holding where it stands: {exc.reason}")
            return
        self.planning_seconds.append(got.seconds)
        self._publish(name, got.track, f"resumed from its actual pose to ({goal[0]:.2f}, {goal[1]:.2f}) from "
                                       f"{got.switch_s:.2f} s, arrival {got.arrival_s:.1f} s ({1000 * got.seconds:.0f} ms)")

    def _finish(self, g: _Goal, code: int, reason: str) -> None:
        if g.future.done():
            return
        if self.active.get(g.robot) is g:
            del self.active[g.robot]
        res = NavigateToPose.Result()
        res.code = code
        res.reason = reason
        if g.robot in self.pose:
            res.final_pose = self._pose_msg(g.robot)
            res.final_position_error = float(math.dist(self.pose[g.robot][:2], g.xy))
        else:
            res.final_position_error = float("nan")
        what = ['reached', 'rejected', 'canceled', 'aborted'][code]
        text = (f"{g.robot}: goal {point_text(*g.xy, decimals=2)} {what}"
                + (f": {reason}" if reason else ""))
        # one call site per severity: rclpy refuses a call site whose severity changes
        if code in (REACHED, CANCELED):
            self.node.get_logger().info(text)
        else:
            self.node.get_logger().warning(text)
        g.future.set_result(res)

    def _yaw(self, name: str) -> Optional[float]:
        return float(self.pose[name][2]) if name in self.pose else None

    def _pose_msg(self, name: str) -> PoseStamped:
        """The robot's latest odometry pose, stamped with that odometry's (simulated) time."""
        ps = PoseStamped()
        ps.header.frame_id = topics.MAP_FRAME
        ps.header.stamp = time_msg(self.odom_t.get(name, self.now))
        x, y, yaw = self.pose[name]
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.z, ps.pose.orientation.w = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
        return ps
