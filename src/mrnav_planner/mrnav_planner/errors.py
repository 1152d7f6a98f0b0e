"""The planner's errors: a robot that has no acceptable path (raised by :func:`mrnav_planner.planner.plan`), or a fleet
whose coordination ran out of time."""
from __future__ import annotations


class PlanningError(RuntimeError):
    """A robot has no acceptable path; ``robot`` names it, ``reason`` says why."""

    def __init__(self, robot: str, reason: str):
        self.robot = robot
        self.reason = reason
        super().__init__(f"robot {robot}: {reason}")

    def __reduce__(self):  # rebuilt from (robot, reason) when it comes back from a worker process
        return PlanningError, (self.robot, self.reason)

    def headline(self) -> str:
        """The error as the ``plan`` command and the planner node say it."""
        return f"no path for robot {self.robot}: {self.reason}"


class PlanningTimeout(PlanningError):
    """The fleet's coordination took longer than ``coordination_time_limit``: nothing more is tried."""

    def __reduce__(self):
        return PlanningTimeout, (self.robot, self.reason)

    def headline(self) -> str:
        return f"no fleet plan within coordination_time_limit: {self.reason}"
