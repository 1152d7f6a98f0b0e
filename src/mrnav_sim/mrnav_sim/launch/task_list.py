"""Task lists (``bringup --tasks FILE``): read, check, schedule, and score tasks. No ROS.

A task list is a YAML list of ``{robot: NAME, goal: [x, y] or [x, y, yaw], at: SIM_TIME_S}`` (``at``
defaults to 0). A robot's tasks run in file order: one starts when the previous one of that robot
is done (reached, or refused / aborted) and its ``at`` has come. The task list replaces the
scenario's goals: each robot starts at its scenario start, and a robot without tasks stays parked
there (:func:`parked_scenario`).

Checks (every problem names the task's index, counted from 0): a mapping with known keys, a robot of
the scenario, a finite goal that a robot can stand at (:func:`mrnav_sim.model.goal_point.point_problem`),
not closer than two radii + clearance to where a robot without tasks stays parked, ``at`` finite and
>= 0. Lengths in metres, times in simulated seconds.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math
from pathlib import Path
from typing import Optional

import numpy as np

from mrnav_sim.model.goal_point import point_problem, yaw_problem
from mrnav_sim.model.scenario import Scenario, with_map_in
from mrnav_sim.model.yaml_file import text_number_hint

KEYS = {"robot", "goal", "at"}


SHOWN_PROBLEMS = 20  # a task list's message lists at most this many problems, then how many more there are


class TaskListError(ValueError):
    """A task list that cannot be used; ``problems`` lists one message per problem (with the task index); the message
    shows the first :data:`SHOWN_PROBLEMS` of them (a list of 10 000 tasks with one bad goal in four printed 2500
    lines)."""

    def __init__(self, source: str, problems: list[str]):
        self.problems = problems
        # one problem on the line, several one per line (as a scenario's); task N is the list's entry N, from 0, as
        # metrics.json's tasks[].index
        shown = [f"  - {p}" for p in problems[:SHOWN_PROBLEMS]]
        if len(problems) > SHOWN_PROBLEMS:
            shown.append(f"  - ... and {len(problems) - SHOWN_PROBLEMS} more problem(s)")
        text = f" {problems[0]}" if len(problems) == 1 else "\n" + "\n".join(shown)
        super().__init__(f"task list {source}:{text}")


@dataclass(frozen=True)
class Task:
    """Task ``index`` of the file: ``robot`` to ``goal`` (x, y) [m] with optional ``yaw`` [rad], not before ``at`` [s]."""

    index: int
    robot: str
    goal: tuple
    yaw: Optional[float]
    at: float


def _number(v) -> bool:
    try:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    except OverflowError:  # an integer too large for a float
        return False


def _hint(values) -> str:
    """`` (... is read as text ...)`` for the numbers written as text among ``values``, else empty."""
    hints = [h for h in map(text_number_hint, values) if h]
    return f" ({'; '.join(hints)})" if hints else ""


def parse_tasks(doc, scenario: Scenario, source: str = "<memory>") -> list[Task]:
    """Check a parsed YAML document (see the module docstring) and return its tasks in file order."""
    if not isinstance(doc, list) or not doc:
        raise TaskListError(source, ["expected a non-empty YAML list of tasks {robot, goal, at}"])
    problems: list[str] = []
    tasks: list[Task] = []
    checked: dict = {}  # goal (x, y) -> point_problem's answer (a fleet's tasks come back to a few places)
    for i, item in enumerate(doc):
        if not isinstance(item, dict):
            problems.append(f"task {i}: expected a mapping with robot, goal and at, got {item!r}")
            continue
        unknown = sorted(map(str, set(item) - KEYS))  # (as text: a key 1 or null beside a word sorts too)
        if unknown:
            problems.append(f"task {i}: unknown key(s) {', '.join(unknown)} (known: robot, goal, at)")
        missing = [k for k in ("robot", "goal") if k not in item]
        if missing:
            problems.append(f"task {i}: missing key(s) {', '.join(missing)} (a task is {{robot, goal, at}})")
        robot = item.get("robot")
        if "robot" in item and robot not in scenario.robot_names:
            problems.append(f"task {i}: robot {robot!r} is not in scenario {scenario.name!r} "
                            f"(robots: {', '.join(scenario.robot_names)})")
        goal = item.get("goal")
        if "goal" in item and not (isinstance(goal, list) and len(goal) in (2, 3) and all(_number(v) for v in goal)):
            problems.append(f"task {i}: goal must be [x, y] or [x, y, yaw] of finite numbers, got {goal!r}"
                            f"{_hint(goal if isinstance(goal, list) else [])}")
            goal = None
        elif goal is not None and len(goal) == 3 and yaw_problem(goal[2]):
            problems.append(f"task {i}: {yaw_problem(goal[2])}")
            goal = None
        at = item.get("at", 0.0)
        if not (_number(at) and at >= 0):
            problems.append(f"task {i}: at must be a number of simulated seconds >= 0, got {at!r}{_hint([at])}")
            at = 0.0
        if goal is not None:
            key = (float(goal[0]), float(goal[1]))
            why = checked[key] if key in checked else checked.setdefault(key, point_problem(scenario, key))
            if why:
                problems.append(f"task {i}: {why}")
        if goal is not None and robot in scenario.robot_names:
            tasks.append(Task(i, robot, (float(goal[0]), float(goal[1])),
                              float(goal[2]) if len(goal) == 3 else None, float(at)))
    busy = {t.robot for t in tasks}
    apart = 2.0 * scenario.robot.radius + scenario.clearance
    for t in tasks:
        for r in scenario.robots:
            if r.name not in busy and r.name != t.robot and math.dist(r.start, t.goal) < apart - 1e-9:
                problems.append(f"task {t.index}: goal ({t.goal[0]:.3f}, {t.goal[1]:.3f}) is "
                                f"{math.dist(r.start, t.goal):.3f} m from robot {r.name}, which has no task and "
                                f"stays parked at its start, closer than two radii + clearance = {apart:.3f} m")
    if problems:
        raise TaskListError(source, problems)
    return tasks


def load_tasks(path, scenario: Scenario) -> list[Task]:
    """Read and check a task list file (:class:`TaskListError` for every problem, including unreadable YAML)."""
    import yaml

    from mrnav_sim.model.yaml_file import load_yaml

    try:
        doc = load_yaml(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise TaskListError(str(path), [f"cannot be read: {exc}"]) from None
    return parse_tasks(doc, scenario, str(path))


def parked_scenario(scenario: Scenario, folder: Path) -> dict:
    """The scenario document of a task-list run, written into ``folder``: every robot's goal is its start (it stands
    parked there); its map, if any, copied into ``folder`` beside it."""
    doc = with_map_in(scenario, folder)
    robots = []
    for r, task in zip(doc.get("robots", []), scenario.robots):
        r = dict(r)
        r["goal"] = [float(task.start[0]), float(task.start[1])]
        robots.append(r)
    doc["robots"] = robots
    return doc


def final_goals(scenario: Scenario, tasks: list[Task]) -> Scenario:
    """The scenario whose goals are each robot's last task goal and yaw (its start and no yaw without tasks): what
    the run's per-robot metrics are measured against."""
    last = {t.robot: t for t in tasks}
    return replace(scenario, robots=tuple(
        replace(r, goal=last[r.name].goal, goal_yaw=last[r.name].yaw) if r.name in last else
        replace(r, goal=r.start, goal_yaw=None) for r in scenario.robots))


def served_goals(scenario: Scenario, ends: dict, tolerance: float = 1e-3,
                 headings: Optional[dict] = None) -> Scenario:
    """The scenario whose goals are where each robot's last plan ends (``bringup --serve``: goals sent at run time).

    ``ends`` maps robot names to the (x, y) [m] of their last plan's last pose. A robot whose plan ends more
    than ``tolerance`` [m] from its scenario goal was sent elsewhere: its goal becomes that end and its goal
    yaw the plan's final heading [rad] from ``headings`` (by name; the launcher knows it where the plan ends in a
    turn in place, which only a goal with a yaw gives), else None; the others, and robots without a plan, keep
    the scenario's goal and yaw.
    """
    robots = []
    headings = headings or {}
    for r in scenario.robots:
        end = ends.get(r.name)
        if end is not None and math.dist(end, r.goal) > tolerance:
            yaw = headings.get(r.name)
            r = replace(r, goal=(float(end[0]), float(end[1])), goal_yaw=None if yaw is None else float(yaw))
        robots.append(r)
    return replace(scenario, robots=tuple(robots))


class Schedule:
    """Which task each robot runs now; fed with the simulated time and the tasks' ends."""

    def __init__(self, tasks: list[Task]) -> None:
        self.tasks = list(tasks)
        self.started: dict[int, float] = {}  # task index -> simulated time it was sent [s]
        self.ended: dict[int, tuple] = {}  # task index -> (reached: bool, result name, reason, t [s])

    def due(self, now: float) -> list[Task]:
        """Tasks to send at simulated time ``now`` [s]: each robot's first unfinished one, when it is not running
        yet and its ``at`` has come."""
        out, seen = [], set()
        for t in self.tasks:
            if t.robot in seen or t.index in self.ended:
                continue
            seen.add(t.robot)
            if t.index not in self.started and now >= t.at - 1e-9:
                out.append(t)
        return out

    def start(self, task: Task, now: float) -> None:
        self.started[task.index] = now

    def end(self, task: Task, reached: bool, result: str, reason: str, now: float) -> None:
        self.ended[task.index] = (reached, result, reason, now)

    @property
    def done(self) -> bool:
        return len(self.ended) == len(self.tasks)

    @property
    def last_end_s(self) -> Optional[float]:
        """Simulated time [s] at which the last task that ended did (reached, refused or aborted); None before."""
        return max((e[3] for e in self.ended.values()), default=None)

    def last_reached(self) -> dict[str, bool]:
        """Per robot with tasks: whether its last task was reached (:func:`last_reached`)."""
        return last_reached((t.robot, bool(self.ended.get(t.index, (False,))[0])) for t in self.tasks)


def last_reached(outcomes) -> dict[str, bool]:
    """Per robot with tasks, from ``(robot, reached)`` pairs in task order (a schedule's, or ``metrics.json``'s
    ``tasks``): whether its last task was reached. A refused, aborted or unfinished last task leaves the robot
    elsewhere than the goal its figures are measured against (:func:`final_goals`): it is not reported reached."""
    out: dict[str, bool] = {}
    for robot, reached in outcomes:
        out[robot] = bool(reached)
    return out


def _why_unended(task: Task, start: Optional[float], end_s: float) -> str:
    """The reason of a task the run ended before it did: one not started whose ``at`` [s] lies beyond the run's end
    ``end_s`` [s] waited for it ("" otherwise: its robot's earlier task had not ended)."""
    if start is None and task.at > end_s:
        return f"its at ({task.at:g} s) was after the run ended ({end_s:.1f} s)"
    return ""


def task_metrics(schedule: Schedule, poses: dict, dt: float, end_s: float, tolerance: float = 0.02) -> list[dict]:
    """Per task: ``reached`` (the planner's result), ``arrival_s`` (first step from which the robot stays within
    ``tolerance`` [m] of the goal, and for a task with a yaw within 0.02 rad of the heading it comes to rest at (after
    its final turn, as a robot's ``arrival_time_s``), until its next task starts or the run ends; None if never),
    and ``final_position_error_m`` (distance to the goal at that moment, None without steps).

    ``poses``: robot -> {step k: (x, y, yaw)} (the launcher's step records).
    """
    from mrnav_sim.launch.metrics import settle_time

    keys = {r: np.array(sorted(p), dtype=np.int64) for r, p in poses.items()}  # each robot's steps, once
    times = {r: k * dt for r, k in keys.items()}  # [s]
    # the earliest start of a later task of the same robot, per task (one pass from the last task: thousands of tasks
    # took seconds each way when each looked at all the others and all the steps)
    until_of, earliest = {}, {}
    for t in sorted(schedule.tasks, key=lambda u: u.index, reverse=True):
        until_of[t.index] = earliest.get(t.robot, end_s)
        if t.index in schedule.started:
            earliest[t.robot] = min(earliest.get(t.robot, math.inf), schedule.started[t.index])
    out = []
    for t in schedule.tasks:
        start = schedule.started.get(t.index)
        steps = []
        if start is not None and t.robot in keys:
            a = int(np.searchsorted(times[t.robot], start - 1e-9, side="left"))
            b = int(np.searchsorted(times[t.robot], until_of[t.index] + 1e-9, side="right"))
            steps = keys[t.robot][a:b].tolist()
        arrival, err = None, None
        if steps:
            pose = np.array([poses[t.robot][k][:3] for k in steps], dtype=float)
            err = float(math.dist(pose[-1, :2], t.goal))
            settled = settle_time(np.array(steps) * dt, pose, t.goal, t.yaw, tolerance)
            if settled is not None:
                arrival = round(settled, 6)
        reached, result, reason, _ = schedule.ended.get(t.index, (False, "not started" if start is None
                                                                  else "unfinished", _why_unended(t, start, end_s),
                                                                  None))
        out.append({"index": t.index, "robot": t.robot, "goal": list(t.goal), "yaw": t.yaw, "at_s": t.at,
                    "started_s": None if start is None else round(start, 6), "reached": bool(reached),
                    "result": result, "reason": reason,
                    "arrival_s": arrival, "final_position_error_m": err})
    return out
