"""Can a robot stand at a point? The workspace and obstacle checks of a goal, for one point, and the range check of
a goal heading.

Used for goals given at run time (the planner's action, task lists, ``mrnav-goal``) and for the scenario's own
headings. Plain numpy; lengths in metres, angles in radians.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from mrnav_sim.model.geometry import nearest_obstacle, obstacle_phrase, wall_distance


LONG_COORDINATE = 1e6
"""[m] a coordinate this large or larger is written in exponent notation in messages (1e300 with three decimals was
a 304-digit number in the refusal, the planner's log and ``mrnav-goal``'s lines)."""


def point_text(x: float, y: float, decimals: int = 3) -> str:
    """``(x, y)`` [m] for a message: ``decimals`` decimals, or 4 significant digits in exponent notation for a
    coordinate of ``LONG_COORDINATE`` or more (``(1e+300, 2.000)``)."""
    def one(v: float) -> str:
        return f"{v:.4g}" if abs(v) >= LONG_COORDINATE else f"{v:.{decimals}f}"

    return f"({one(float(x))}, {one(float(y))})"


def point_problem(scenario, point) -> Optional[str]:
    """Why a robot of ``scenario`` cannot stand at ``point`` (x, y) [m], or None when it can.

    Refused: not finite, outside the workspace, closer than radius + clearance to a wall or an obstacle.
    """
    g = np.asarray(point, dtype=float).reshape(-1)
    if g.size < 2 or not np.all(np.isfinite(g[:2])):
        return f"goal {g.tolist()} is not a finite position"
    pt = g[None, :2]
    x, y = float(g[0]), float(g[1])
    margin = scenario.safety_radius
    wall = float(wall_distance(scenario.workspace.bounds, pt)[0])
    if wall < 0.0:
        return f"goal {point_text(x, y)} is outside the workspace {list(scenario.workspace.bounds)}"
    if wall < margin:
        return (f"goal ({x:.3f}, {y:.3f}) is {wall:.3f} m from a wall, closer than radius + clearance "
                f"= {margin:.3f} m")
    if scenario.obstacles:
        hit = nearest_obstacle(list(scenario.obstacles), pt)
        if hit[1] < margin:
            return f"goal ({x:.3f}, {y:.3f}) is {obstacle_phrase(scenario.obstacles, *hit, map_from=scenario.map_from)}, closer than radius + " \
                   f"clearance = {margin:.3f} m"
    return None


# [rad] a yaw this far beyond a full turn is still taken for one: 2 pi written with four decimals, 6.2832, is 7e-6 over
FULL_TURN_SLACK = 1e-3


def yaw_problem(yaw: float) -> Optional[str]:
    """Why ``yaw`` [rad] is not a heading to accept, or None: more than a full turn (|yaw| > 2 pi, give or take
    ``FULL_TURN_SLACK``, a rounded 2 pi) is taken for degrees given for radians (90 for a quarter turn), as a
    scenario's start and goal yaw are."""
    if abs(float(yaw)) > 2.0 * math.pi + FULL_TURN_SLACK:
        return (f"yaw {float(yaw):g} rad is more than a full turn (the yaw is in radians, within [-2 pi, 2 pi]: "
                f"degrees given for radians?)")
    return None
