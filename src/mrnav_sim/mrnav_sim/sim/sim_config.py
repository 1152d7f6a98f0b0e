"""Parameters of the simulator node, declared once (see :mod:`mrnav_sim.model.config_schema`)."""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from mrnav_sim.model.config_schema import check_choices, param


@dataclass(frozen=True)
class SimConfig:
    """Configuration of ``sim_node``; robot names, initial poses and robot parameters come from the scenario."""

    scenario: str = field(default="", metadata=param("Path to the scenario YAML file (mrnav_sim.model.scenario schema)"))
    mode: str = field(default="lockstep", metadata=param(
        "lockstep: advance when every live robot answered step k (or its deadline passed); "
        "realtime: step on a wall-clock timer with each robot's latest command", choices=("lockstep", "realtime")))
    autostart: bool = field(default=True, metadata=param(
        "Start simulated time at once; if false wait for a call of the /mrnav/sim/start service (std_srvs/Trigger)"))
    command_deadline: float = field(default=0.5, metadata=param(
        "Lockstep: wall-clock time to wait for a robot's command before counting the step as missed (unless "
        "lockstep_wait_limit keeps waiting for a controller still on the graph)", "s"))
    lockstep_wait_limit: float = field(default=0.0, metadata=param(
        "Lockstep: past command_deadline, keep waiting for a robot whose controller is still on the graph (its "
        "wheel_cmd has a publisher) up to this wall-clock time in all; 0 = never (a miss at the deadline)", "s"))
    watchdog_timeout: float = field(default=0.5, metadata=param(
        "Simulated time without commands after which a robot is stopped (it restarts when commands resume)", "s"))
    realtime_factor: float = field(default=1.0, metadata=param(
        "Realtime mode: simulated seconds per wall-clock second", ""))
    max_sim_time: float = field(default=0.0, metadata=param(
        "Stop stepping (keep publishing) at this simulated time; 0 = no limit", "s"))
    pause_at: float = field(default=0.0, metadata=param(
        "Pause simulated time once when it reaches this time (no odometry goes out for that step) until "
        "/mrnav/sim/start is called again; for fault injection at a known step and for inspection; 0 = never", "s"))
    idle_period: float = field(default=0.2, metadata=param(
        "Wall-clock period of odometry and /clock republishing while time is not running", "s"))
    initial_yaw_from_plan: bool = field(default=True, metadata=param(
        "Before the start, face each robot whose scenario start has no yaw along its plan's first pose"))
    status_every: int = field(default=10, metadata=param("Publish /mrnav/sim_status every this many steps", ""))
    parked_realtime: bool = field(default=False, metadata=param(
        "Lockstep: while every live robot commands exactly zero (the fleet parked), step at the realtime pace "
        "(realtime_factor) instead of as fast as the commands come; any other step at once. Results are the same "
        "(a lockstep step waits for every command either way); bringup --serve sets it, so that a fleet waiting for "
        "goals does not simulate hours a minute"))

    def __post_init__(self) -> None:
        check_choices(self)
        for name in ("command_deadline", "watchdog_timeout", "realtime_factor", "idle_period"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"parameter {name!r} must be > 0, got {value!r}")
        if not math.isfinite(self.lockstep_wait_limit) or self.lockstep_wait_limit < 0:
            raise ValueError(f"parameter 'lockstep_wait_limit' must be >= 0, got {self.lockstep_wait_limit!r}")
        if not math.isfinite(self.pause_at) or self.pause_at < 0:
            raise ValueError(f"parameter 'pause_at' must be >= 0, got {self.pause_at!r}")
        if not math.isfinite(self.max_sim_time) or self.max_sim_time < 0:
            raise ValueError(f"parameter 'max_sim_time' must be >= 0, got {self.max_sim_time!r}")
        if self.status_every < 1:
            raise ValueError(f"parameter 'status_every' must be >= 1, got {self.status_every!r}")
