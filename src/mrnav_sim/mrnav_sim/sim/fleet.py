"""Kinematic fleet simulator core: N robots, Eqs. 1 to 3, saturation, watchdog and counters.

Pure numpy, no ROS. Time enters as ``dt`` and as step indices; the
lockstep / realtime pacing and the messaging live in :mod:`mrnav_sim.sim.sim_node`.

Semantics
---------
The fleet is at step ``k`` (simulated time ``k * dt``). :meth:`FleetSimulator.advance`
takes one wheel command per robot (a NaN row means "no command for this
step"), saturates, applies Eqs. 1 to 3 and moves to step ``k + 1``. A robot
without a command for the step, or held by the watchdog, drives at zero speed.

Watchdog: a robot whose most recent accepted command is older than
``watchdog_timeout`` seconds of simulated time is *stale*: it is stopped and
counted, and it becomes live again as soon as a command arrives.

Disturbances (optional, :mod:`mrnav_sim.sim.disturbances`): the saturated
commands go through the disturbance core (drop, latency, lag, acceleration
limit, slip, noise) before Eqs. 1 to 3; ``state`` stays the true pose and
``estimate`` is what the odometry reports (equal to ``state`` without them).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np

from mrnav_sim.sim.disturbances import NONE, Actuators, Disturbances, Odometry
from mrnav_sim.model.kinematics import RobotParams, body_velocity, saturate, step


@dataclass
class StepReport:
    """What happened in one :meth:`FleetSimulator.advance` call (arrays of shape (N,))."""

    applied: np.ndarray        # (N, 2) wheel speeds actually applied [m/s] (with disturbances: after latency and lag)
    saturated: np.ndarray      # (N,) bool
    missing: np.ndarray        # (N,) bool: no command for this step
    watchdog_stopped: np.ndarray  # (N,) bool: stale robots held at zero


class FleetSimulator:
    """State and bookkeeping of N differential-drive robots simulated together.

    Parameters
    ----------
    names : sequence of str
        Robot names, in the order of the state rows.
    poses : (N, 3) array [m, m, rad]
        Initial poses.
    params : RobotParams
        Shared robot parameters.
    dt : float
        Sample time T [s].
    watchdog_timeout : float
        Simulated seconds without a command after which a robot is stopped [s].
    disturbances : Disturbances
        The scenario's ``disturbances`` section (default: none, the ideal robot).
    """

    def __init__(self, names: Sequence[str], poses: np.ndarray, params: RobotParams, dt: float,
                 watchdog_timeout: float = 0.5, disturbances: Disturbances = NONE) -> None:
        poses = np.asarray(poses, dtype=float).reshape(len(names), 3)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        if not math.isfinite(watchdog_timeout) or watchdog_timeout <= 0:
            raise ValueError(f"watchdog_timeout must be > 0 s, got {watchdog_timeout!r}")
        self.names = list(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.params = params
        self.dt = float(dt)
        self.watchdog_timeout = float(watchdog_timeout)
        self.state = poses.copy()
        self.k = 0
        n = len(self.names)
        self.last_applied = np.zeros((n, 2))
        self.last_command_time = np.zeros(n)  # grace: every robot counts as live at t = 0
        self.missed = np.zeros(n, dtype=np.int64)
        self.saturated = np.zeros(n, dtype=np.int64)
        self.rejected = np.zeros(n, dtype=np.int64)
        self.stopped = np.zeros(n, dtype=bool)
        self.disturbances = disturbances
        self.actuators = Actuators.from_config(disturbances, n, dt) if disturbances.actuation_active else None
        self.odometry = Odometry.from_config(disturbances, n, dt) if disturbances.odometry_active else None
        self.estimate = self.state if self.odometry is None else self.state.copy()

    @property
    def time(self) -> float:
        """Simulated time of the current step [s]."""
        return self.k * self.dt

    def step_of(self, stamp_s: float) -> int:
        """Step index whose time is nearest ``stamp_s`` [s]."""
        return int(round(stamp_s / self.dt))

    @staticmethod
    def command_problem(left: float, right: float) -> Optional[str]:
        """Reason a command is unusable (non-finite values), or None if it is fine."""
        if not (math.isfinite(left) and math.isfinite(right)):
            return f"non-finite wheel speeds (left={left}, right={right})"
        return None

    def note_command(self, i: int, stamp_s: float) -> bool:
        """Record a valid command of robot ``i`` answering time ``stamp_s``; True if it revived a stale robot.

        A stamp ahead of the simulated time (a controller stamping with its own clock) counts as now: taken as it is,
        it kept the robot fresh until that time came, and the watchdog never stopped it when it then went silent."""
        self.last_command_time[i] = max(self.last_command_time[i], min(stamp_s, self.time))
        was_stopped = bool(self.stopped[i])
        self.stopped[i] = self.is_stale(i)
        return was_stopped and not self.stopped[i]

    def is_stale(self, i: int) -> bool:
        """True if robot ``i`` has had no command for longer than the watchdog timeout."""
        return (self.time - self.last_command_time[i]) > self.watchdog_timeout + 1e-9

    def live(self) -> np.ndarray:
        """(N,) bool: robots the lockstep waits for (not stopped by the watchdog)."""
        # Vectorised: the simulator asks on every command, so a per-robot loop here costs O(N^2) per step.
        return (self.time - self.last_command_time) <= self.watchdog_timeout + 1e-9

    def advance(self, commands: np.ndarray) -> StepReport:
        """Apply one command per robot for the current step and move to the next step.

        Parameters
        ----------
        commands : (N, 2) array [m/s]
            ``[v_left, v_right]`` per robot; a row of NaN means no command.
        """
        cmds = np.asarray(commands, dtype=float).reshape(len(self.names), 2)
        missing = ~np.all(np.isfinite(cmds), axis=1)
        stale = ~self.live()
        applied = np.where((missing | stale)[:, np.newaxis], 0.0, np.nan_to_num(cmds))
        applied, sat = saturate(applied, self.params.max_wheel_speed)
        self.saturated += sat
        ground = applied
        if self.actuators is not None:
            ground = self.actuators.apply(applied)
            applied = self.actuators.wheels.copy()
        self.state = step(self.state, ground, self.dt, self.params)
        self.estimate = self.state if self.odometry is None else self.odometry.observe(self.state)
        self.last_applied = applied
        self.k += 1
        self.stopped = ~self.live()
        return StepReport(applied=applied, saturated=sat, missing=missing, watchdog_stopped=stale)

    def pose_variance(self) -> Optional[np.ndarray]:
        """(N, 3) variance [m^2, m^2, rad^2] of ``estimate`` along x, y and yaw (the odometry model's,
        :meth:`mrnav_sim.sim.disturbances.Odometry.pose_variance`); None when the odometry is exact."""
        return None if self.odometry is None else self.odometry.pose_variance()

    def twist_variance(self) -> Optional[np.ndarray]:
        """(N, 2) variance [(m/s)^2, (rad/s)^2] of :meth:`velocities` about the ground's motion (the wheel noise's,
        :meth:`mrnav_sim.sim.disturbances.Actuators.twist_variance`); None without wheel noise."""
        if self.actuators is None or not np.any(self.actuators.noise > 0):
            return None
        return self.actuators.twist_variance(self.params.wheel_base)

    def set_yaw(self, i: int, yaw: float) -> None:
        """Set robot ``i``'s heading [rad] before the start (true pose and estimate)."""
        self.state[i, 2] = yaw
        self.estimate[i, 2] = yaw

    def velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear [m/s] and yaw rate [rad/s] of the last applied wheel speeds (the encoders'), (N,) each."""
        return body_velocity(self.last_applied, self.params)
