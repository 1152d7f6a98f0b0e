"""The launcher's progress line during a mission (pure: the caller gives each robot's latest status).

Up to ``PER_ROBOT_UP_TO`` robots the line lists each robot (``robot1  45%  2.10 m (tracking)``). A larger fleet
gets one summary instead, since 100 robots made a line of about 4000 characters twice a second: how many robots
are in each state, the least and the median progress, and the robots farthest from their goals (the ones to
look at).
"""
from __future__ import annotations

import math
import statistics
from collections import Counter
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

PER_ROBOT_UP_TO = 8
"""Largest fleet whose progress line lists every robot."""
FARTHEST = 3
"""How many robots farthest from their goals a fleet's summary names."""


def progress_now(progress: float, tracking: bool, stamp_s: float, now_s: float, span_s: float) -> float:
    """A robot's progress along its reference at simulated time ``now_s`` [s], from its controller's latest status.

    The status says ``progress`` (0 to 1) at its ``stamp_s`` [s]; while the controller tracks, the reference's
    ``span_s`` [s] (last sample's time less the first's) runs on with simulated time, so the fraction grows by
    ``(now_s - stamp_s) / span_s`` up to 1 (statuses come at most every ``status_wall_period`` of wall time, the
    distance to the goal is the latest pose's). Any other state keeps the status's figure.
    """
    if not tracking or not span_s > 0 or not math.isfinite(stamp_s):
        return float(progress)
    return float(min(1.0, progress + max(now_s - stamp_s, 0.0) / span_s))


def path_fraction(time_fraction: float, t: np.ndarray, s: np.ndarray) -> float:
    """The fraction of a reference's path length passed when ``time_fraction`` (0 to 1) of its time has: ``t`` (M,)
    [s] its poses' stamps, ``s`` (M,) [m] the path length up to each pose. A reference that waits long (a goal served
    at run time takes the parked robot's reference over from its start) is not shown mostly done before the robot
    moves; a reference that never moves (a turn in place only) keeps its time fraction."""
    if len(t) < 2 or not s[-1] > 1e-9 or not t[-1] > t[0]:
        return float(time_fraction)
    return float(np.interp(t[0] + time_fraction * (t[-1] - t[0]), t, s) / s[-1])


def shown_state(state: str, status_stamp_s: float, plan_received_s: Optional[float],
                served: Optional[str] = None) -> str:
    """The state a robot's progress line shows: its controller's ``state`` name, except when the controller
    reached a goal (its status stamped ``status_stamp_s`` [s]) and a later plan was received (at simulated time
    ``plan_received_s`` [s]): "next plan since t = ... s" (the controller says "goal reached" until that plan starts
    moving it, while the distance shown is already to the new plan's end); or when the end it reached is where a
    served goal ``served`` ("canceled", "aborted": its NavigateToPose result) stopped it: "holding (canceled)"."""
    if state == "goal reached" and plan_received_s is not None and math.isfinite(status_stamp_s) \
            and plan_received_s > status_stamp_s + 1e-9:
        return f"next plan since t = {plan_received_s:.1f} s"
    if state == "goal reached" and served in ("canceled", "aborted"):
        return f"holding ({served})"
    return state


@dataclass(frozen=True)
class RobotProgress:
    """One robot's latest status as the launcher saw it."""

    name: str
    progress: Optional[float]     # fraction of its reference done, 0 to 1; None before its first status
    distance_to_goal: float       # [m]; NaN when unknown
    state: str                    # the controller state's name ("tracking", "goal reached", "no status", ...)


PAUSE_HINT_AFTER_S = 2.0
"""[s] of wall time paused after which the progress line says how to resume: a live re-plan pauses simulated time
for as long as it plans (milliseconds to a second or so) and resumes it itself, a ``pause_at`` pause waits for the
user."""


def progress_line(sim_time: float, real_time_factor: float, robots: Sequence[RobotProgress], paused: bool = False,
                  paused_for: float = math.inf) -> str:
    """``t = <sim_time> s  x<factor> real time | ...``: every robot, or a fleet's summary (see the module);
    ``paused``: simulated time stands still after the start (``pause_at``, a pause for a re-plan), said first, with
    how to resume once it has lasted ``paused_for`` >= :data:`PAUSE_HINT_AFTER_S` seconds of wall time."""
    pause = ""
    if paused:
        pause = "PAUSED (service call /mrnav/sim/start resumes) | " if paused_for >= PAUSE_HINT_AFTER_S else \
            "paused | "
    head = f"t = {sim_time:6.1f} s  x{real_time_factor:5.1f} real time | " + pause
    if len(robots) <= PER_ROBOT_UP_TO:
        return head + " | ".join(
            f"{r.name} {'  -' if r.progress is None else f'{100 * r.progress:3.0f}%'} {r.distance_to_goal:5.2f} m "
            f"({r.state})" for r in robots)
    states = Counter(r.state for r in robots)
    parts = [f"{len(robots)} robots: " + ", ".join(f"{k} {s}" for s, k in states.most_common())]
    done = [r.progress for r in robots if r.progress is not None]
    if done:
        parts.append(f"progress {100 * min(done):.0f}% least, {100 * statistics.median(done):.0f}% median")
    known = [r for r in robots if math.isfinite(r.distance_to_goal) and r.state != "goal reached"]
    if known:  # (none once every robot has arrived: the states say it all)
        far = sorted(known, key=lambda r: -r.distance_to_goal)[:FARTHEST]
        parts.append("farthest from goal: " + ", ".join(f"{r.name} {r.distance_to_goal:.2f} m ({r.state})"
                                                        for r in far))
    return head + " | ".join(parts)
