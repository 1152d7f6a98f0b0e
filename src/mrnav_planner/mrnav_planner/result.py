"""What the planner returns: a :class:`Plan` of one :class:`RobotPlan` per robot, each with its timed
:class:`Reference`.

No ROS; lengths in metres, times in seconds, angles in radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Plan", "RobotPlan", "Reference"]


@dataclass(frozen=True)
class Reference:
    """Timed reference, one sample every T: ``t`` [s] (start delay + k T), ``x``, ``y`` [m], ``yaw`` [rad]."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray

    @property
    def xy(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])


@dataclass(frozen=True)
class RobotPlan:
    """One robot's plan.

    Attributes
    ----------
    name : str
    qo_waypoints : (N, 2) array [m]
        The quarter-orbit cell path (start, cell nodes, goal).
    waypoints : (M, 2) array [m]
        The final (tightened) polyline the reference is built through.
    reference : Reference
    length_m : float
        Length of the timed reference polyline [m].
    planning_time_s : float
        Wall-clock time spent planning this robot [s].
    iterations : int
        PSO iterations used.
    cost_history : tuple of float
        Best PSO cost after each iteration (index 0: initial swarm) [m + penalty].
    start_delay_s : float
        Time the robot waits at its start [s].
    curve : str
        Reference kind actually used (spline, polynomial, polyline).
    clearance_m : float
        Smallest exact distance of the reference polyline to obstacles and walls [m].
    peak_wheel_speed : float
        Largest wheel rim speed needed to follow the reference [m/s].
    notes : tuple of str
        What was done beyond the plain pipeline (fall-backs, re-planning).
    peak_wheel_step : float
        Largest change of a wheel rim speed from one sample of the reference to the next [m/s]: tight turns
        and stops of the reference itself show here (a controller's commands can change no less).
    """

    name: str
    qo_waypoints: np.ndarray
    waypoints: np.ndarray
    reference: Reference
    length_m: float
    planning_time_s: float
    iterations: int
    cost_history: tuple
    start_delay_s: float
    curve: str
    clearance_m: float
    peak_wheel_speed: float
    notes: tuple = ()
    peak_wheel_step: float = 0.0


@dataclass(frozen=True)
class Plan:
    """The plan of a scenario: one :class:`RobotPlan` per robot in scenario order."""

    scenario: str
    seed: int
    robots: tuple
    notes: tuple = field(default=())

    @property
    def makespan_s(self) -> float:
        """The last planned arrival [s] from the plan's start: the latest end of a reference (start delays included)."""
        return max((float(r.reference.t[-1]) for r in self.robots), default=0.0)

    @property
    def sum_of_costs_s(self) -> float:
        """The sum of the planned arrivals [s] (each reference's end, from the plan's start)."""
        return float(sum(float(r.reference.t[-1]) for r in self.robots))

    @property
    def planning_time_s(self) -> float:
        """Wall-clock time the plan took [s]: the robots' planning times add up to it (each robot's is its solo
        path's plus an equal share of the fleet's coordination)."""
        return float(sum(r.planning_time_s for r in self.robots))

    def positions(self, times) -> np.ndarray:
        """Every robot's planned position (R, K, 2) [m] at ``times`` (K,) [s] from the plan's start, robots in
        scenario order: linear between the reference's samples, at its start before its first sample (a start
        delay) and at its goal after its last (parked)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return np.stack([np.column_stack([np.interp(times, r.reference.t, r.reference.x),
                                          np.interp(times, r.reference.t, r.reference.y)]) for r in self.robots]) \
            if self.robots else np.zeros((0, len(times), 2))

    def robot(self, name: str) -> RobotPlan:
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(name)
