"""``start_gate``: start simulated time once every controller is ready; park the graph when all have arrived.

The launcher does this itself; ``launch/mission.launch.py`` runs this node instead, so that
the graph started by ``ros2 launch`` runs the same way: it waits until every robot's
``/<robot>/controller_status`` (latched) is HOLDING, TRACKING, HOMING or GOAL_REACHED (a
controller is only ready with a valid plan), then calls ``/mrnav/sim/start`` (std_srvs/Trigger)
until the simulator accepts. When every robot has reached its goal it switches the simulator to
realtime (``/mrnav/sim/set_realtime``, as ``bringup --hold`` does, so that a lockstep graph does
not spin at full speed with parked robots) and exits 0. A FAULT status ends it with exit 1 (the
status message is logged).

Parameters: ``scenario`` (path of the scenario YAML: the robots to wait for).

Run: ``python -m mrnav_sim.launch.start_gate --ros-args -p scenario:=config/paper_three_robots.yaml``
"""
from __future__ import annotations

import sys
import time
from typing import Optional

from rclpy.node import Node

from mrnav_msgs.msg import ControllerStatus
from std_srvs.srv import SetBool, Trigger

from mrnav_sim.ros import topics
from mrnav_sim.ros.node_main import spin_node
from mrnav_sim.model.scenario import ScenarioError, load_scenario

READY = {ControllerStatus.HOLDING, ControllerStatus.TRACKING, ControllerStatus.HOMING, ControllerStatus.GOAL_REACHED}
RETRY_PERIOD = 0.5  # [s wall] between start requests the simulator refused


class StartGate(Node):
    """Waits for every controller to be ready, then triggers the simulator's start."""

    def __init__(self, **kwargs) -> None:
        super().__init__("start_gate", **kwargs)
        path = self.declare_parameter("scenario", "").value
        if not path:
            raise ValueError("parameter 'scenario' (path of the scenario YAML) is required")
        try:
            self.robots = load_scenario(path).robot_names
        except ScenarioError as exc:
            raise ValueError(str(exc)) from None
        self.states: dict[str, int] = {}
        for name in self.robots:
            self.create_subscription(ControllerStatus, f"/{name}/{topics.CONTROLLER_STATUS}",
                                     lambda m, n=name: self._on_status(n, m), topics.LATCHED)
        self.client = self.create_client(Trigger, topics.SIM_START_SERVICE)
        self.realtime_client = self.create_client(SetBool, "/mrnav/sim/set_realtime")
        self.started = False
        self.pending = None
        self.last_try = 0.0
        self.stop_requested = False
        self.exit_code = 0
        self.create_timer(0.05, self._tick)
        self.get_logger().info(f"waiting for the controllers of {', '.join(self.robots)}")

    def _on_status(self, name: str, msg: ControllerStatus) -> None:
        self.states[name] = int(msg.state)
        if msg.state == ControllerStatus.FAULT:
            self.get_logger().error(f"{name}: controller FAULT before the start: {msg.message}")
            self.exit_code, self.stop_requested = 1, True

    def _tick(self) -> None:
        if self.stop_requested:
            return
        if self.pending is not None:
            if not self.pending.done():
                return
            result: Optional[Trigger.Response] = self.pending.result()
            self.pending = None
            if result is not None and result.success:
                if self.started:
                    self.get_logger().info("every robot reached its goal; simulator switched to realtime")
                    self.stop_requested = True
                    return
                self.get_logger().info(f"simulated time started ({result.message})")
                self.started = True
        if self.started:
            arrived = all(self.states.get(n) == ControllerStatus.GOAL_REACHED for n in self.robots)
            if arrived and self.pending is None and self.realtime_client.service_is_ready():
                self.pending = self.realtime_client.call_async(SetBool.Request(data=True))
            return
        ready = all(self.states.get(n) in READY for n in self.robots)
        if ready and self.client.service_is_ready() and time.monotonic() - self.last_try > RETRY_PERIOD:
            self.last_try = time.monotonic()
            self.pending = self.client.call_async(Trigger.Request())


def main(args: Optional[list[str]] = None) -> int:
    return spin_node(StartGate, "start_gate", args)


if __name__ == "__main__":
    sys.exit(main())
