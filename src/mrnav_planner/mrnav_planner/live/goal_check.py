"""Is a run-time goal acceptable? The checks of a scenario goal, for one new goal.

A goal is refused (with the reason) when it lies outside the workspace, closer than radius +
clearance to a wall or an obstacle, or closer than two radii + clearance to the place where another
robot stands parked (its goal, or where it stopped). Reachability is decided by planning itself.
Plain numpy, no ROS; lengths in metres.
"""
from __future__ import annotations

import math
from typing import Mapping, Optional

import numpy as np

from mrnav_sim.model.geometry import min_signed_distance, wall_distance
from mrnav_sim.model.scenario import Scenario


def goal_problem(scenario: Scenario, robot: str, goal, parked: Mapping[str, tuple]) -> Optional[str]:
    """The reason why ``goal`` (x, y) [m] cannot be robot ``robot``'s goal, or None when it can.

    ``parked`` maps the other robots' names to where they will stand still (x, y) [m] (their goals, or
    where they stopped).
    """
    if robot not in scenario.robot_names:
        return f"no robot {robot!r} in scenario {scenario.name!r} (robots: {', '.join(scenario.robot_names)})"
    g = np.asarray(goal, dtype=float).reshape(-1)
    if g.size < 2 or not np.all(np.isfinite(g[:2])):
        return f"goal {list(g)} is not a finite position"
    pt = g[None, :2]
    margin = scenario.safety_radius
    wall = float(wall_distance(scenario.workspace.bounds, pt)[0])
    x, y = float(g[0]), float(g[1])
    if wall < 0.0:
        return f"goal ({x:.3f}, {y:.3f}) is outside the workspace {list(scenario.workspace.bounds)}"
    if wall < margin:
        return (f"goal ({x:.3f}, {y:.3f}) is {wall:.3f} m from a wall, closer than radius + clearance "
                f"= {margin:.3f} m")
    if scenario.obstacles:
        d = float(min_signed_distance(list(scenario.obstacles), pt)[0])
        if d < margin:
            where = "inside an obstacle" if d < 0 else f"{d:.3f} m from an obstacle"
            return f"goal ({x:.3f}, {y:.3f}) is {where}, closer than radius + clearance = {margin:.3f} m"
    apart = 2.0 * scenario.robot.radius + scenario.clearance
    for name, p in parked.items():
        if name != robot and math.dist(p[:2], (x, y)) < apart - 1e-9:
            return (f"goal ({x:.3f}, {y:.3f}) is {math.dist(p[:2], (x, y)):.3f} m from where robot {name} stands "
                    f"parked ({p[0]:.3f}, {p[1]:.3f}), closer than two radii + clearance = {apart:.3f} m")
    return None
