"""The launcher's observer node: records plans, controller status and every simulation step of the fleet.

It needs only one message per step (``/mrnav/fleet_step``, from the simulator)
whatever the number of robots, so recording costs the graph almost nothing;
tracking errors are computed against each robot's timed plan. With ``batched_steps``
it takes the same records in batches instead (``/mrnav/fleet_steps``, those of about
``status_every`` steps in one message): a split graph's launchers, which need them only
for progress and the report, then wake once per batch, not once per step.
"""
from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter

from mrnav_msgs.msg import ControllerStatus, FleetStep, FleetStepBatch, SimStatus
from nav_msgs.msg import Path
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from mrnav_sim.ros import topics
from mrnav_sim.launch.homing_time import HomingTimer
from mrnav_sim.launch.progress_line import path_fraction, progress_now
from mrnav_sim.ros.ros_conversions import final_turn_heading, path_arrays, time_seconds
from mrnav_sim.launch.run_log import RobotLog, stitch_reference
from mrnav_sim.model.scenario import Scenario

STATE_NAMES = {ControllerStatus.WAITING_FOR_PLAN: "waiting for plan", ControllerStatus.HOLDING: "holding",
               ControllerStatus.TRACKING: "tracking", ControllerStatus.HOMING: "homing",
               ControllerStatus.GOAL_REACHED: "goal reached", ControllerStatus.FAULT: "FAULT"}


def ready_ident(launcher: str, robots, interfaces: Optional[str] = None) -> str:
    """What a launcher says on ``/mrnav/launcher_ready``: its id (``host:pid``), after `` interfaces=`` the digest
    of its mrnav_msgs (:func:`mrnav_sim.ros.interface_digest.interface_digest`, this process's by default) and,
    after `` robots=``, the robots whose controllers it runs, comma-separated (none: it runs no controllers)."""
    if interfaces is None:
        from mrnav_sim.ros.interface_digest import interface_digest

        interfaces = interface_digest()
    return f"{launcher} interfaces={interfaces} robots={','.join(robots)}"


def doubled_robots(idents, own_ident: Optional[str] = None) -> dict[str, list[str]]:
    """Robots whose controllers two or more launchers run (the launchers of ``idents`` and ``own_ident``,
    :func:`ready_ident`): robot -> the launchers' ``host:pid``. Two controllers of one robot both command it, and
    the simulator takes the first command of each step: the other one's run is not what it reports."""
    runs: dict[str, list[str]] = {}
    for ident in sorted(set(idents) | ({own_ident} if own_ident else set())):
        who = ident.partition(" ")[0]
        for robot in announced_robots([ident]):
            runs.setdefault(robot, []).append(who)
    return {robot: whos for robot, whos in sorted(runs.items()) if len(whos) > 1}


def other_interfaces(idents, mine: str) -> list[str]:
    """The launchers of ``idents`` (:func:`ready_ident`) whose mrnav_msgs differ from ``mine`` (a digest), as
    ``host:pid (interfaces DIGEST)``; one of an mrnav before the digest (no `` interfaces=``) counts as different."""
    out = []
    for ident in sorted(idents):
        who, _, rest = ident.partition(" ")
        theirs = rest.partition("interfaces=")[2].split(" ")[0] if "interfaces=" in rest else None
        if theirs != mine:
            out.append(f"{who} (interfaces {theirs or 'of an mrnav without the digest'})")
    return out


def announced_robots(idents) -> set[str]:
    """The robots whose controllers the launchers of ``idents`` (:func:`ready_ident`) run; an id without the
    robots part names none."""
    out: set[str] = set()
    for ident in idents:
        _, sep, robots = ident.partition(" robots=")
        if sep:
            out.update(r for r in robots.split(",") if r)
    return out


GOAL_STATES = {1: "accepted", 2: "executing", 3: "canceling", 4: "succeeded", 5: "canceled", 6: "aborted"}
"""action_msgs/msg/GoalStatus codes by name."""
TERMINAL_STATES = ("succeeded", "canceled", "aborted")


class MissionMonitor(Node):
    """Subscribes the mission's plans, controller status and step records and keeps them."""

    def launchers(self) -> int:
        """How many launchers are on the graph (their monitor nodes, named like this one), this one included."""
        name = self.get_name()
        return sum(1 for n, _ in self.get_node_names_and_namespaces() if n == name)

    def unmatched_observers(self) -> int:
        """How many launchers on the graph (their monitor node, named like this one) this node does not yet see
        subscribed to the step records (``/mrnav/fleet_step`` or ``/mrnav/fleet_steps``) and ``/mrnav/sim_status``
        (the most of the two counts)."""
        name = self.get_name()
        launchers = self.launchers()

        def subscribed(*names: str) -> int:
            return sum(1 for topic in names for info in self.get_subscriptions_info_by_topic(topic)
                       if info.node_name == name)
        return max(launchers - subscribed(topics.FLEET_STEP, topics.FLEET_STEPS), launchers - subscribed(topics.SIM_STATUS))

    def __init__(self, scenario: Scenario, context=None, batched_steps: bool = False, goal_results: bool = False) -> None:
        super().__init__("mrnav_bringup", context=context,
                         parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, False)])
        self.scenario = scenario
        self.dt = scenario.sample_time
        names = scenario.robot_names
        self.plans: dict[str, Path] = {}
        self.references: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # the reference in force over the run
        self.plan_spans: dict[str, float] = {}  # [s] from the latest plan's first stamp to its last
        self.plan_lengths: dict[str, tuple] = {}  # the latest plan's stamps (M,) [s] and path length to each pose [m]
        self.plan_received_s: dict[str, float] = {}  # [s] simulated time at which the latest plan came
        self.status: dict[str, ControllerStatus] = {}
        self.status_wall: dict[str, float] = {}
        self.status_count = 0  # controller_status messages received so far (a change to look at)
        self.goal_time: dict[str, float] = {}  # simulated time [s] of each robot's first GOAL_REACHED status
        self.poses: dict[str, dict[int, tuple]] = {n: {} for n in names}
        self.odom: dict[str, dict[int, tuple]] = {n: {} for n in names}
        self.cmds: dict[str, dict[int, tuple]] = {n: {} for n in names}
        self.cmd_limit_violations: dict[str, int] = {n: 0 for n in names}
        self.homing: dict[str, HomingTimer] = {n: HomingTimer() for n in names}
        self.sim_status: Optional[SimStatus] = None
        self.planner_progress = ""  # last progress line of planner_node
        self.last_step = 0
        self.create_subscription(String, topics.PLANNER_PROGRESS, self._on_planner_progress, topics.LATCHED)
        self.ready_launchers: set[str] = set()  # ids of the other launchers that said they are ready (split graph)
        self.create_subscription(String, topics.LAUNCHER_READY, self._on_launcher_ready, topics.LATCHED_EACH)
        self._ready_pub = None
        self._own_ident: Optional[str] = None
        self._plan_subs: dict = {}
        for n in names:
            self._subscribe_plan(n)
            self.create_subscription(ControllerStatus, f"/{n}/{topics.CONTROLLER_STATUS}",
                                     lambda m, n=n: self._on_status(n, m), topics.LATCHED)
        if batched_steps:
            self.create_subscription(FleetStepBatch, topics.FLEET_STEPS, self._on_steps, topics.RECORD)
        else:
            self.create_subscription(FleetStep, topics.FLEET_STEP, self._on_step, topics.RECORD)
        self.create_subscription(SimStatus, topics.SIM_STATUS, self._on_sim_status, topics.STREAM)
        self.goal_results: dict[str, str] = {}  # robot -> how its latest goal served ended (goal_results only)
        self._latest_goal: dict[str, bytes] = {}  # robot -> uuid of its latest goal in the action status
        self._goal_seen: dict[str, dict] = {}  # robot -> {uuid: the order this monitor first saw it in}
        self._refused: dict[bytes, bool] = {}  # goal uuid -> refused (result code REJECTED); absent: not known yet
        self._result_clients: dict = {}
        self._goal_ended: dict[str, tuple[bytes, float]] = {}  # robot -> (uuid, wall time) its latest goal ended
        self.plan_received_wall: dict[str, float] = {}  # robot -> time.monotonic() its latest plan came
        if goal_results:  # the goals served (--serve): each robot's action status, latched as action servers keep it
            from action_msgs.msg import GoalStatusArray
            from mrnav_msgs.action import NavigateToPose

            for n in names:
                action = f"/{n}/{topics.NAVIGATE_ACTION}/_action"
                self.create_subscription(GoalStatusArray, f"{action}/status",
                                         lambda m, n=n: self._on_goal_status(n, m), topics.LATCHED)
                self._result_clients[n] = self.create_client(NavigateToPose.Impl.GetResultService,
                                                             f"{action}/get_result")
        self.start_client = self.create_client(Trigger, topics.SIM_START_SERVICE)
        self.realtime_client = self.create_client(SetBool, "/mrnav/sim/set_realtime")
        self.pause_client = self.create_client(Trigger, topics.SIM_PAUSE_SERVICE)

    def _subscribe_plan(self, name: str) -> None:
        self._plan_subs[name] = self.create_subscription(Path, f"/{name}/{topics.PLAN}",
                                                         lambda m, n=name: self._on_plan(n, m), topics.LATCHED)

    def resubscribe_plans(self, names) -> None:
        """Make the plan subscriptions of ``names`` again: a new reader is matched, and given the latched plan, anew."""
        for n in names:
            self.destroy_subscription(self._plan_subs.pop(n))
            self._subscribe_plan(n)

    def _on_launcher_ready(self, msg: String) -> None:
        if msg.data != self._own_ident:  # (this node hears its own announcement too)
            self.ready_launchers.add(msg.data)

    def announce_ready(self, ident: str) -> None:
        """Say on ``/mrnav/launcher_ready`` (latched) that this launcher has every plan and its controllers ready."""
        self._own_ident = ident
        if self._ready_pub is None:
            self._ready_pub = self.create_publisher(String, topics.LAUNCHER_READY, topics.LATCHED_EACH)
            self._ready_pub.publish(String(data=ident))

    def _on_plan(self, name: str, msg: Path) -> None:
        self.plans[name] = msg
        self.plan_received_s[name] = self.sim_time
        self.plan_received_wall[name] = time.monotonic()
        if msg.poses:
            _, t, xy, yaw = path_arrays(msg)
            self.plan_spans[name] = float(t[-1] - t[0])
            self.plan_lengths[name] = (t, np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]))
            self.references[name] = stitch_reference(self.references.get(name), (t, np.column_stack([xy, yaw])))

    def _on_planner_progress(self, msg: String) -> None:
        self.planner_progress = msg.data

    def _on_goal_status(self, name: str, msg) -> None:
        """The state of the latest goal (by acceptance time) of an action status array (action_msgs).

        A goal the server refused after accepting it (outside the map, in an obstacle, unreachable: the result's
        code REJECTED) ends in the action state ABORTED, like one given up on the way; its result, asked for once
        from the action's ``get_result`` service, tells the two apart, and such a goal counts as ``rejected``."""
        if not msg.status_list:
            return
        # (two goals accepted while simulated time stands still share a stamp: on a tie the one this monitor saw
        # first is the older, and of two first seen together the later in the list, the server's acceptance order
        # as it keeps it; max by stamp alone took the older)
        seen = self._goal_seen.setdefault(name, {})
        for g in msg.status_list:
            seen.setdefault(bytes(g.goal_info.goal_id.uuid), len(seen))
        latest = max(enumerate(msg.status_list), key=lambda ig: (time_seconds(ig[1].goal_info.stamp),
                                                                 seen[bytes(ig[1].goal_info.goal_id.uuid)], ig[0]))[1]
        uuid = bytes(latest.goal_info.goal_id.uuid)
        self._latest_goal[name] = uuid
        state = GOAL_STATES.get(int(latest.status), "unknown")
        if state in TERMINAL_STATES and self._goal_ended.get(name, (None,))[0] != uuid:
            self._goal_ended[name] = (uuid, time.monotonic())
        if state == "aborted":
            if self._refused.get(uuid):
                state = "rejected"
            elif uuid not in self._refused and name in self._result_clients:
                self._ask_result(name, latest.goal_info.goal_id)
        self.goal_results[name] = state

    def served_results(self) -> dict[str, str]:
        """:attr:`goal_results`, with ``superseded`` where a plan came after the robot's latest action goal ended: a
        goal through ``/<robot>/goal_pose`` (which has no action status) or a re-plan took the robot on from there,
        so the action's result is not how the robot's run ended."""
        out = dict(self.goal_results)
        for name in out:
            ended = self._goal_ended.get(name)
            if ended is not None and ended[0] == self._latest_goal.get(name) \
                    and self.plan_received_wall.get(name, -math.inf) > ended[1]:
                out[name] = "superseded"
        return out

    def _ask_result(self, name: str, goal_id) -> None:
        client = self._result_clients[name]
        uuid = bytes(goal_id.uuid)
        self._refused[uuid] = False  # asked once; stays "aborted" unless the answer says refused
        request = client.srv_type.Request()
        request.goal_id = goal_id

        def answered(future, name=name, uuid=uuid) -> None:
            response = future.result()
            if response is None or int(response.result.code) != response.result.REJECTED:
                return
            self._refused[uuid] = True
            if self._latest_goal.get(name) == uuid and self.goal_results.get(name) == "aborted":
                self.goal_results[name] = "rejected"

        client.call_async(request).add_done_callback(answered)

    def _on_status(self, name: str, msg: ControllerStatus) -> None:
        self.status[name] = msg
        self.status_wall[name] = time.monotonic()
        self.status_count += 1
        if msg.state == ControllerStatus.GOAL_REACHED and name not in self.goal_time:
            self.goal_time[name] = time_seconds(msg.header.stamp)
        self.homing[name].update(msg.state == ControllerStatus.HOMING, time_seconds(msg.header.stamp))

    def _on_step(self, msg: FleetStep) -> None:
        k = int(msg.step)
        limit = self.scenario.robot.max_wheel_speed
        for i, name in enumerate(msg.robot_names):
            if name not in self.poses:
                continue
            self.poses[name][k] = (msg.x[i], msg.y[i], msg.yaw[i])
            if len(msg.odom_x) == len(msg.robot_names):
                self.odom[name][k] = (msg.odom_x[i], msg.odom_y[i], msg.odom_yaw[i])
            left, right = msg.left_cmd[i], msg.right_cmd[i]
            self.cmds[name][k] = (left, right)
            if math.isfinite(left) and math.isfinite(right) and max(abs(left), abs(right)) > limit + 1e-9:
                self.cmd_limit_violations[name] += 1
        self.last_step = max(self.last_step, k + 1)

    def _on_steps(self, msg: FleetStepBatch) -> None:
        for step in msg.steps:
            self._on_step(step)

    def _on_sim_status(self, msg: SimStatus) -> None:
        self.sim_status = msg
        self.last_step = max(self.last_step, int(msg.step))

    # ---------------------------------------------------------------- queries
    @property
    def sim_time(self) -> float:
        """Simulated time reached [s]."""
        return self.last_step * self.dt

    def state_of(self, name: str) -> Optional[int]:
        msg = self.status.get(name)
        return None if msg is None else int(msg.state)

    def missed(self) -> dict[str, int]:
        s = self.sim_status
        if s is None:
            return {}
        return {n: int(m) for n, m in zip(s.robot_names, s.missed_deadlines)}

    @property
    def logged_until(self) -> float:
        """Simulated time of the latest step record received [s] (-1 before the first)."""
        steps = [max(p) for p in self.poses.values() if p]
        return max(steps) * self.dt if steps else -1.0
    def last_moving_step(self, name: str) -> int:
        """The last step at which robot ``name`` was commanded a non-zero wheel speed (-1: never)."""
        moving = [k for k, (left, right) in self.cmds[name].items()
                  if math.isfinite(left) and math.isfinite(right) and (left != 0.0 or right != 0.0)]
        return max(moving, default=-1)

    def homing_steps(self, name: str, t_end: Optional[float] = None) -> int:
        """Simulation steps robot ``name`` spent under the go-to-goal law after its reference's end (HOMING),
        counting an unfinished interval up to ``t_end`` [s] (default: the simulated time reached)."""
        return self.homing[name].steps(self.dt, self.sim_time if t_end is None else t_end)

    def progress(self, name: str) -> Optional[float]:
        """Fraction of robot ``name``'s reference path passed at the simulated time reached: its controller's latest
        status (the fraction of the reference's time) carried on to now while it tracks
        (:func:`~mrnav_sim.launch.progress_line.progress_now`), as a fraction of the path's length
        (:func:`~mrnav_sim.launch.progress_line.path_fraction`); None before any status."""
        msg = self.status.get(name)
        if msg is None:
            return None
        span = self.plan_spans.get(name, 0.0)  # (the latest plan's: the controller's progress is along it)
        now = progress_now(msg.progress, msg.state == ControllerStatus.TRACKING, time_seconds(msg.header.stamp),
                           self.sim_time, span)
        if msg.state == ControllerStatus.GOAL_REACHED or name not in self.plan_lengths:
            return now
        return path_fraction(now, *self.plan_lengths[name])

    def plan_received(self, name: str) -> Optional[float]:
        """Simulated time [s] at which robot ``name``'s latest plan was received; None before any."""
        return self.plan_received_s.get(name)

    def status_stamp(self, name: str) -> float:
        """Stamp [s] of robot ``name``'s latest controller status (NaN before any)."""
        msg = self.status.get(name)
        return math.nan if msg is None else time_seconds(msg.header.stamp)

    def plan_end(self, name: str) -> Optional[tuple]:
        """(x, y) [m] of the last pose of robot ``name``'s latest plan (None before any plan)."""
        msg = self.plans.get(name)
        if msg is None or not msg.poses:
            return None
        p = msg.poses[-1].pose.position
        return (float(p.x), float(p.y))

    def plan_end_heading(self, name: str) -> Optional[float]:
        """The final heading [rad] of robot ``name``'s latest plan where it ends in a turn in place, else None
        (:func:`.ros_conversions.final_turn_heading`; None before any plan)."""
        msg = self.plans.get(name)
        return None if msg is None else final_turn_heading(msg)

    def distance_to_goal(self, name: str, goal: Optional[tuple] = None) -> float:
        """Distance [m] from robot ``name``'s last logged pose to ``goal`` (default: its scenario goal); NaN before
        any step."""
        if not self.poses[name]:
            return math.nan
        x, y, _ = self.poses[name][max(self.poses[name])]
        return math.dist((x, y), self.scenario.task(name).goal if goal is None else goal)

    def logs(self) -> list[RobotLog]:
        return [RobotLog.from_steps(n, self.dt, self.poses[n], self.cmds[n], self.references.get(n), self.odom[n])
                for n in self.scenario.robot_names]
