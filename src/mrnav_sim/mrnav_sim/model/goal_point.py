"""Can a robot stand at a point? The workspace and obstacle checks of a goal, for one point.

Used for goals given at run time (the planner's action, task lists). Plain numpy; lengths in metres.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from mrnav_sim.model.geometry import min_signed_distance, wall_distance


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
        return f"goal ({x:.3f}, {y:.3f}) is outside the workspace {list(scenario.workspace.bounds)}"
    if wall < margin:
        return (f"goal ({x:.3f}, {y:.3f}) is {wall:.3f} m from a wall, closer than radius + clearance "
                f"= {margin:.3f} m")
    if scenario.obstacles:
        d = float(min_signed_distance(list(scenario.obstacles), pt)[0])
        if d < margin:
            where = "inside an obstacle" if d < 0 else f"{d:.3f} m from an obstacle"
            return f"goal ({x:.3f}, {y:.3f}) is {where}, closer than radius + clearance = {margin:.3f} m"
    return None
