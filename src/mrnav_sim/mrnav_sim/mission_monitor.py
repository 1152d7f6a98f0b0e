"""The launcher's observer node: records plans, odometry, commands, errors and status of every robot."""
from __future__ import annotations

import math
import time
from typing import Optional

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from mrnav_msgs.msg import ControllerStatus, SimStatus, TrackingError, WheelVelocities
from nav_msgs.msg import Odometry, Path
from std_srvs.srv import SetBool, Trigger

from . import topics
from .ros_conversions import quaternion_yaw, time_seconds
from .run_log import RobotLog
from .scenario import Scenario

# Deep queues: the observer must not lose samples when it falls behind for a moment.
RECORD = QoSProfile(depth=2000, reliability=topics.STREAM.reliability, durability=topics.STREAM.durability,
                    history=topics.STREAM.history)

STATE_NAMES = {ControllerStatus.WAITING_FOR_PLAN: "waiting for plan", ControllerStatus.HOLDING: "holding",
               ControllerStatus.TRACKING: "tracking", ControllerStatus.HOMING: "homing",
               ControllerStatus.GOAL_REACHED: "goal reached", ControllerStatus.FAULT: "FAULT"}


class MissionMonitor(Node):
    """Subscribes every topic of the mission and keeps the samples, keyed by simulation step."""

    def __init__(self, scenario: Scenario, context=None) -> None:
        super().__init__("mrnav_bringup", context=context,
                         parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, False)])
        self.scenario = scenario
        self.dt = scenario.sample_time
        names = scenario.robot_names
        self.plans: dict[str, Path] = {}
        self.status: dict[str, ControllerStatus] = {}
        self.status_wall: dict[str, float] = {}
        self.odom: dict[str, dict[int, tuple]] = {n: {} for n in names}
        self.cmd: dict[str, dict[int, tuple]] = {n: {} for n in names}
        self.err: dict[str, dict[int, tuple]] = {n: {} for n in names}
        self.cmd_limit_violations: dict[str, int] = {n: 0 for n in names}
        self.sim_status: Optional[SimStatus] = None
        self.last_step = 0
        for n in names:
            self.create_subscription(Path, f"/{n}/{topics.PLAN}", lambda m, n=n: self.plans.__setitem__(n, m),
                                     topics.LATCHED)
            self.create_subscription(ControllerStatus, f"/{n}/{topics.CONTROLLER_STATUS}",
                                     lambda m, n=n: self._on_status(n, m), topics.LATCHED)
            self.create_subscription(Odometry, f"/{n}/{topics.ODOM}", lambda m, n=n: self._on_odom(n, m), RECORD)
            self.create_subscription(WheelVelocities, f"/{n}/{topics.WHEEL_CMD}", lambda m, n=n: self._on_cmd(n, m),
                                     RECORD)
            self.create_subscription(TrackingError, f"/{n}/{topics.TRACKING_ERROR}",
                                     lambda m, n=n: self._on_err(n, m), RECORD)
        self.create_subscription(SimStatus, topics.SIM_STATUS, self._on_sim_status, RECORD)
        self.start_client = self.create_client(Trigger, topics.SIM_START_SERVICE)
        self.realtime_client = self.create_client(SetBool, "/mrnav/sim/set_realtime")

    def _step(self, stamp) -> int:
        return int(round(time_seconds(stamp) / self.dt))

    def _on_status(self, name: str, msg: ControllerStatus) -> None:
        self.status[name] = msg
        self.status_wall[name] = time.monotonic()

    def _on_odom(self, name: str, msg: Odometry) -> None:
        k = self._step(msg.header.stamp)
        p = msg.pose.pose
        self.odom[name][k] = (p.position.x, p.position.y, quaternion_yaw(p.orientation))
        self.last_step = max(self.last_step, k)

    def _on_cmd(self, name: str, msg: WheelVelocities) -> None:
        self.cmd[name][self._step(msg.header.stamp)] = (msg.left, msg.right)
        limit = self.scenario.robot.max_wheel_speed
        if not (abs(msg.left) <= limit + 1e-9 and abs(msg.right) <= limit + 1e-9):
            self.cmd_limit_violations[name] += 1

    def _on_err(self, name: str, msg: TrackingError) -> None:
        self.err[name][self._step(msg.header.stamp)] = (msg.ex, msg.ey, msg.eyaw, msg.ex_map, msg.ey_map,
                                                        msg.eyaw_map, msg.x_ref, msg.y_ref, msg.yaw_ref)

    def _on_sim_status(self, msg: SimStatus) -> None:
        self.sim_status = msg
        self.last_step = max(self.last_step, int(msg.step))

    # ---------------------------------------------------------------- queries
    @property
    def sim_time(self) -> float:
        return self.last_step * self.dt

    def state_of(self, name: str) -> Optional[int]:
        msg = self.status.get(name)
        return None if msg is None else int(msg.state)

    def missed(self) -> dict[str, int]:
        s = self.sim_status
        if s is None:
            return {}
        return {n: int(m) for n, m in zip(s.robot_names, s.missed_deadlines)}

    def distance_to_goal(self, name: str) -> float:
        if not self.odom[name]:
            return math.nan
        x, y, _ = self.odom[name][max(self.odom[name])]
        return math.dist((x, y), self.scenario.task(name).goal)

    def logs(self) -> list[RobotLog]:
        return [RobotLog.from_samples(n, self.dt, self.odom[n], self.cmd[n], self.err[n])
                for n in self.scenario.robot_names]
