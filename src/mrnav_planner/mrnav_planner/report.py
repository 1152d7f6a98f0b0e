"""The JSON layout of a plan (shared by the ``plan`` command and the node's ``report_file``).

::

    {"scenario": name, "seed": N,
     "robots": [{"name": str,
                 "length_m": float,            # length of the timed reference polyline [m]
                 "planning_time_s": float,     # wall-clock planning time of this robot [s]
                 "start_delay_s": float,       # time the robot waits at its start [s]
                 "waypoints": [[x, y], ...],   # final (tightened) path the reference goes through [m]
                 "reference": {"t": [...], "x": [...], "y": [...], "yaw": [...]},
                                               # t = start_delay + k T [s]; x, y [m]; yaw [rad]
                 "qo_waypoints": [[x, y], ...],# quarter-orbit cell path [m]
                 "cost_history": [...],        # best PSO cost after each iteration (index 0: initial swarm)
                 "iterations": int,            # PSO iterations used
                 "curve": str,                 # spline | polynomial | polyline
                 "clearance_m": float,         # smallest exact distance to obstacles and walls [m]
                 "peak_wheel_speed": float,    # [m/s]
                 "peak_wheel_step": float,     # largest change of a wheel speed from one sample to the next [m/s]
                 "notes": [str, ...]}, ...],
     "notes": [str, ...],
     "makespan_s": float,              # the last planned arrival (a reference's end) from the plan's start [s]
     "sum_of_costs_s": float,          # the sum of the planned arrivals [s]
     "planning_time_s": float}         # wall-clock time of the whole plan [s] (the robots' times add up to it)
"""
from __future__ import annotations

import json
from pathlib import Path

from mrnav_sim.launch.whole_file import write_text_whole

from .planner import Plan


def _pts(a) -> list:
    return [[round(float(x), 6), round(float(y), 6)] for x, y in a]


def _vals(a, nd: int = 6) -> list:
    return [round(float(v), nd) for v in a]


def plan_to_dict(plan: Plan) -> dict:
    """The plan as the JSON-ready dict described in the module docstring."""
    robots = []
    for r in plan.robots:
        robots.append({
            "name": r.name,
            "length_m": round(r.length_m, 6),
            "planning_time_s": round(r.planning_time_s, 6),
            "start_delay_s": round(r.start_delay_s, 6),
            "waypoints": _pts(r.waypoints),
            "reference": {"t": _vals(r.reference.t), "x": _vals(r.reference.x), "y": _vals(r.reference.y),
                          "yaw": _vals(r.reference.yaw)},
            "qo_waypoints": _pts(r.qo_waypoints),
            "cost_history": _vals(r.cost_history),
            "iterations": int(r.iterations),
            "curve": r.curve,
            "clearance_m": round(r.clearance_m, 6),
            "peak_wheel_speed": round(r.peak_wheel_speed, 6),
            "peak_wheel_step": round(r.peak_wheel_step, 6),
            "notes": list(r.notes),
        })
    return {"scenario": plan.scenario, "seed": plan.seed, "robots": robots, "notes": list(plan.notes),
            "makespan_s": round(plan.makespan_s, 6), "sum_of_costs_s": round(plan.sum_of_costs_s, 6),
            "planning_time_s": round(plan.planning_time_s, 6)}


def write_plan(plan: Plan, path: str | Path) -> None:
    """Write the plan's JSON to ``path`` (parent folders created), whole or not at all (a full disk leaves no
    truncated file: :func:`mrnav_sim.launch.whole_file.written_whole`); raises OSError where it cannot."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text_whole(p, json.dumps(plan_to_dict(plan), indent=1) + "\n")
