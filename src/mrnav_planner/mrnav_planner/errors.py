"""The planner's errors: a robot that has no acceptable path (raised by :func:`mrnav_planner.planner.plan`), or a fleet
whose coordination ran out of time.

Besides its words, an error of the fleet's coordination says where: ``place`` (x, y) [m], the robot it could not
get past (``blocker``) and each robot's solo path (``paths``). :meth:`PlanningError.report` gives it all as JSON-ready
data, which the ``plan`` command draws (:mod:`mrnav_sim.launch.plan_failure`) and the planner node writes beside
its report for ``bringup`` to draw."""
from __future__ import annotations

from typing import Mapping, Optional

import numpy as np


class PlanningError(RuntimeError):
    """A robot has no acceptable path; ``robot`` names it, ``reason`` says why.

    Optional, where known: ``place`` (x, y) [m] where it failed, ``blocker`` the name of the robot it could not get
    past, ``paths`` each robot's solo path by name ((K, 2) arrays [m], map frame), ``also`` the names of the other
    robots that have no path of their own either."""

    def __init__(self, robot: str, reason: str, place: Optional[tuple] = None, blocker: Optional[str] = None,
                 paths: Optional[Mapping[str, np.ndarray]] = None, also: tuple = ()):
        self.robot = robot
        self.reason = reason
        self.place = None if place is None else (float(place[0]), float(place[1]))
        self.blocker = blocker
        self.paths = None if paths is None else dict(paths)
        self.also = tuple(also)
        super().__init__(f"robot {robot}: {reason}")

    def __reduce__(self):  # rebuilt from its fields when it comes back from a worker process
        return type(self), (self.robot, self.reason, self.place, self.blocker, self.paths, self.also)

    def headline(self) -> str:
        """The error as the ``plan`` command and the planner node say it."""
        return f"no path for robot {self.robot}: {self.reason}"

    def report(self) -> dict:
        """The failure report, JSON-ready: ``robot``, ``reason``, ``headline``, ``timeout`` (bool), ``blocker``
        (name or null), ``place`` ([x, y] [m] or null), ``also`` (names), ``paths`` (name -> [[x, y], ...] [m],
        rounded to 0.1 mm; {} when the robots' solo paths are not known)."""
        return {"robot": self.robot, "reason": self.reason, "headline": self.headline(),
                "timeout": isinstance(self, PlanningTimeout), "blocker": self.blocker,
                "place": None if self.place is None else [round(v, 4) for v in self.place],
                "also": list(self.also),
                "paths": {k: np.round(np.asarray(v, dtype=float), 4).tolist() for k, v in (self.paths or {}).items()}}


class PlanningTimeout(PlanningError):
    """The fleet's coordination took longer than ``coordination_time_limit``: nothing more is tried."""

    def headline(self) -> str:
        return f"no fleet plan within coordination_time_limit: {self.reason}"


class PlanningTooLarge(PlanningError):
    """A robot's velocity tuning in the fleet's coordination would need more memory than it may take (a sample time
    too fine for its path's length): nothing more is tried."""
