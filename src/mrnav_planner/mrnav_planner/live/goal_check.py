"""Is a run-time goal acceptable? The checks of a scenario goal, for one new goal.

A goal is refused (with the reason) when it lies outside the workspace, closer than radius +
clearance to a wall or an obstacle, or closer than two radii + clearance to the place where another
robot stands parked (its goal, or where it stopped), or when its orientation quaternion is not finite.
Reachability is decided by planning itself. Plain numpy, no ROS; lengths in metres, angles in radians.
"""
from __future__ import annotations

import math
from typing import Mapping, Optional

from mrnav_sim.model.goal_point import point_problem
from mrnav_sim.model.scenario import Scenario


def goal_problem(scenario: Scenario, robot: str, goal, parked: Mapping[str, tuple]) -> Optional[str]:
    """The reason why ``goal`` (x, y) [m] cannot be robot ``robot``'s goal, or None when it can.

    ``parked`` maps the other robots' names to where they will stand still (x, y) [m] (their goals, or
    where they stopped).
    """
    if robot not in scenario.robot_names:
        return f"no robot {robot!r} in scenario {scenario.name!r} (robots: {', '.join(scenario.robot_names)})"
    problem = point_problem(scenario, goal)
    if problem:
        return problem
    x, y = float(goal[0]), float(goal[1])
    apart = 2.0 * scenario.robot.radius + scenario.clearance
    for name, p in parked.items():
        if name != robot and math.dist(p[:2], (x, y)) < apart - 1e-9:
            return (f"goal ({x:.3f}, {y:.3f}) is {math.dist(p[:2], (x, y)):.3f} m from ({p[0]:.3f}, {p[1]:.3f}), "
                    f"where robot {name} stands parked or will park at the end of its plan: closer than two radii + "
                    f"clearance = {apart:.3f} m")
    return None


def orientation_problem(x: float, y: float, z: float, w: float) -> Optional[str]:
    """Why the quaternion (``x``, ``y``, ``z``, ``w``) cannot be a goal's orientation, or None when it can: a NaN or
    infinite component gives no heading (it was driven as a goal without one). Any norm is taken, as tf2 reads it;
    all zero means "no goal heading" (:func:`goal_yaw`)."""
    q = (float(x), float(y), float(z), float(w))
    if all(math.isfinite(v) for v in q):
        return None
    return (f"goal orientation (x, y, z, w) = ({', '.join(f'{v:g}' for v in q)}) is not finite: no heading can be "
            "read from it (an all-zero orientation means no goal heading)")


def goal_yaw(x: float, y: float, z: float, w: float) -> Optional[float]:
    """The goal heading [rad] about +z of the quaternion (``x``, ``y``, ``z``, ``w``) (roll and pitch ignored), of any
    finite norm: scaled by its largest component first, so that 1e200 or 1e-200 components give the heading of the
    normalised quaternion, not NaN or 0; None for all zero ("no goal heading"); NaN when not finite
    (:func:`orientation_problem` refuses it)."""
    q = [float(v) for v in (x, y, z, w)]
    scale = max(abs(v) for v in q)
    if scale == 0.0:
        return None
    if not math.isfinite(scale):
        return math.nan
    x, y, z, w = (v / scale for v in q)
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)
