"""Parameters of ``controller_node``: one frozen dataclass (schema, defaults, units, validation).

Declared as ROS parameters by :func:`mrnav_sim.ros.ros_params.declare_config`;
see ``config/controller.yaml`` for a parameter file.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from mrnav_sim.model.config_schema import check_choices, param

from mrnav_controller.control.controllers import CONTROLLERS


@dataclass(frozen=True)
class ControllerConfig:
    """Configuration of one robot's tracking controller node."""

    model_file: str = field(default="", metadata=param(
        "MERNN model file; empty: the shipped default model (src/mrnav_controller/models/mernn_default.json)"))
    robot_name: str = field(default="", metadata=param(
        "robot name (frame <robot>/base_link); empty: the node's namespace without '/'"))
    controller: str = field(default="mernn", metadata=param(
        "tracking law", choices=CONTROLLERS))
    goal_tolerance: float = field(default=0.02, metadata=param(
        "distance to the goal at which the robot stops and reports GOAL_REACHED", unit="m"))
    heading_tolerance: float = field(default=0.02, metadata=param(
        "when the plan ends with a turn in place (a goal yaw), GOAL_REACHED also needs the heading within this "
        "of the plan's last orientation (the in-place rotation law keeps turning until then)", unit="rad"))
    scenario: str = field(default="", metadata=param(
        "scenario YAML giving the robot parameters and sample time; empty: the paper's robot, T = 0.1 s"))
    actuator_predictor: bool = field(default=True, metadata=param(
        "MERNN only: see the robot through the actuator predictor of the scenario's actuator lag and command "
        "latency (its disturbances section; none: no change), as the shipped model was trained"))
    retime_distance: float = field(default=0.3, metadata=param(
        "distance behind the timed reference beyond which the rest of the reference is re-timed from the "
        "closest path point (resume after a restart)", unit="m"))
    fault_distance: float = field(default=1.0, metadata=param(
        "a robot this far from its path (not merely behind on it), or from its goal after the reference's end, is "
        "stopped and reports FAULT (it is lost: the go-to-goal law knows no obstacles); at least retime_distance",
        unit="m"))
    homing_speed: float = field(default=0.15, metadata=param(
        "speed limit while homing to the goal after the reference's end", unit="m/s"))
    status_period: float = field(default=1.0, metadata=param(
        "period of the controller_status publication in simulated time (also on every state change)", unit="s"))
    status_wall_period: float = field(default=0.25, metadata=param(
        "least wall time from a controller_status to the next periodic one (state changes never wait): a lockstep "
        "run far faster than real time sends fewer; 0 = simulated time alone", unit="s"))
    status_wall_rate: float = field(default=40.0, metadata=param(
        "most periodic controller_status messages per wall second of all the controllers in one process together: "
        "with many controllers composed in one process each waits longer than status_wall_period (100 controllers: "
        "2.5 s); 0 = no such limit", unit="1/s"))
    inject_fault_at: float = field(default=-1.0, metadata=param(
        "fault injection for tests: raise an exception in the odometry callback at the first sample at or after "
        "this simulated time; negative: never", unit="s"))

    def __post_init__(self) -> None:
        check_choices(self)
        for name in ("goal_tolerance", "heading_tolerance", "retime_distance", "fault_distance", "homing_speed",
                     "status_period"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"parameter {name!r} must be finite and > 0, got {value!r}")
        if not math.isfinite(self.status_wall_period) or self.status_wall_period < 0:
            raise ValueError(f"parameter 'status_wall_period' must be finite and >= 0, got {self.status_wall_period!r}")
        if not math.isfinite(self.status_wall_rate) or self.status_wall_rate < 0:
            raise ValueError(f"parameter 'status_wall_rate' must be finite and >= 0, got {self.status_wall_rate!r}")
