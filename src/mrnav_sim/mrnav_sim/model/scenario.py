"""The scenario file: the one input format of mrnav (schema, loading and validation).

A scenario is a YAML file in SI units and the REP 103 ``map`` frame
(x right/east, y up/north, yaw counter-clockwise from +x)::

    name: paper-three-robots
    workspace: {xmin: 0.0, ymin: 0.0, xmax: 7.0, ymax: 7.0}      # [m]
    sample_time: 0.1                                             # T [s]
    robot: {radius: 0.15, wheel_radius: 0.075, wheel_base: 0.2, max_wheel_speed: 1.0}
    clearance: 0.05       # path keeps radius + clearance from obstacles and walls [m]
    nominal_speed: 0.15   # optional, speed along the path [m/s]
    obstacles:
      - {type: circle, center: [3.2, 2.85], radius: 0.55}
      - {type: rectangle, min: [2.0, 3.9], max: [2.5, 4.9]}
      - {type: polygon, vertices: [[4.0, 1.0], [4.6, 1.2], [4.3, 1.9]]}
    robots:
      - {name: robot1, start: [0.5, 4.6], goal: [5.9, 1.1]}
      - {name: robot2, start: [1.0, 1.0], goal: [6.0, 6.0], nominal_speed: 0.3}   # its own speed [m/s]
    disturbances: {seed: 7, wheel_noise: 0.05}   # optional, see mrnav_sim.sim.disturbances
    map: lab.yaml         # optional: a map_server map (YAML + PGM), relative to this file
    map_block: 0.1        # optional [m]: its cells taken in blocks of about this size (0: each cell)

Required keys: ``name``, ``workspace``, ``robots`` (``workspace`` defaults to the map's extent where a ``map`` is
given). The ``map``'s blocked cells (occupied or unknown, :mod:`mrnav_sim.model.occupancy_map`) become rectangle
obstacles after the file's own (``Scenario.map_from`` on), cut to the workspace, in blocks of about ``map_block``
(default 0.1 m; a block is blocked when any of its cells is, so obstacles only grow, by less than a block).

Defaults: ``sample_time``
0.1 s, ``robot`` as in the paper (radius 0.15 m, wheel radius 0.075 m, wheel
base 0.2 m, 1 m/s), ``clearance`` 0.05 m, ``nominal_speed`` 0.15 m/s, no
obstacles. A robot's ``start`` may carry a third element, the initial yaw
[rad]; without it the robot is placed facing along its planned path. Its
``goal`` may carry one too, the goal yaw [rad]: the robot ends with a turn in
place to it (without it the robot ends facing along the path's end). Its
optional ``nominal_speed`` [m/s] is the speed its references are timed at
instead of the scenario's (a fleet of faster and slower robots; the size and
the wheels stay the fleet's ``robot``).
The optional ``disturbances`` section (wheel slip and noise, actuator lag,
command latency and drops, odometry drift; all off by default) is
validated by :func:`mrnav_sim.sim.disturbances.parse_disturbances`.

This module is the only owner of the schema: the planner, simulator,
controller and launcher all read scenarios through :func:`load_scenario`.
Validation collects *every* problem, one clear message each, and raises a
single :class:`ScenarioError` listing them.
"""
from __future__ import annotations

import difflib

from dataclasses import dataclass, field
import functools
import math
from pathlib import Path
import re
from typing import Any, Optional

import numpy as np
import yaml

from mrnav_sim.sim.disturbances import NONE, Disturbances, parse_disturbances
from mrnav_sim.model.geometry import (Circle, Obstacle, Polygon, Rectangle, nearest_obstacle, obstacle_phrase,
                                      wall_distance)
from mrnav_sim.model.goal_point import yaw_problem
from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.model.occupancy_map import MapError, OccupancyMap, load_map
from mrnav_sim.model.text_file import read_text
from mrnav_sim.model.yaml_file import load_yaml, number_message, text_number_hint

ROBOT_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MAX_ROBOT_NAME = 64
"""Longest robot name [characters]. The name prefixes every topic, action and node name of the robot, and ROS
refuses a topic name beyond 247 characters (255 less the DDS prefix): the longest, the action topics
``/<name>/navigate_to_pose/_action/feedback`` and ``.../status`` (and their DDS service names, longer still), must stay
well within it."""
MAX_REFERENCE_SAMPLES = 1_000_000
"""Most samples a robot's reference may need on the straight line from its start to its goal (distance / (speed T)):
beyond it the sample time or the speed is a slip (a reference of a million samples is 28 h at T = 0.1 s), and the
planner's arrays would take gigabytes (T = 1e-9 s asked numpy for 256 GiB)."""

MAX_SAMPLE_TIME = 1.0
"""Longest sample time T [s] a scenario may have: a control period beyond it is a unit slip, not a robot."""
MAX_RADIUS_PER_WHEEL_BASE = 10.0  # a robot's radius beyond this many wheel bases is a unit slip, not a robot
MAX_ROBOT_SIZE_M = 5.0  # [m] a radius, wheel radius or wheel base beyond it is a whole robot in centimetres
MAX_WHEEL_SPEED = 20.0  # [m/s] (72 km/h) a wheel-speed limit beyond it is given in cm/s
CLEARANCE_HINT_M = 1.0  # [m] a clearance this large that makes starts or goals fail is hinted as centimetres
TOP_KEYS = {"name", "workspace", "sample_time", "robot", "clearance", "nominal_speed", "obstacles", "robots",
            "disturbances", "map", "map_block"}
MAX_MAP_BLOCK = 1.0  # [m] blocks of a map's cells beyond it are centimetres given for metres
DEFAULT_MAP_BLOCK = 0.1
"""[m] a map's cells are taken in blocks of about this size for its obstacles (see occupancy_map.rectangles)."""
REQUIRED_TOP_KEYS = {"name", "workspace", "robots"}  # with a ``map``, ``workspace`` defaults to the map's extent
WORKSPACE_KEYS = ("xmin", "ymin", "xmax", "ymax")
ROBOT_PARAM_KEYS = ("radius", "wheel_radius", "wheel_base", "max_wheel_speed")
OBSTACLE_KEYS = {"circle": {"type", "center", "radius"}, "rectangle": {"type", "min", "max"},
                 "polygon": {"type", "vertices"}}
ROBOT_KEYS = {"name", "start", "goal", "nominal_speed"}
REQUIRED_ROBOT_KEYS = {"name", "start", "goal"}


class ScenarioError(ValueError):
    """A scenario file that cannot be used; ``problems`` lists one message per problem."""

    def __init__(self, source: str, problems: list[str]):
        self.source = source
        self.problems = list(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"invalid scenario {source}:\n{lines}")


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned rectangular workspace in the map frame [m]."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.ymin, self.xmax, self.ymax)

    @property
    def size(self) -> tuple[float, float]:
        return (self.xmax - self.xmin, self.ymax - self.ymin)


@dataclass(frozen=True)
class RobotTask:
    """One robot's mission: ``start`` and ``goal`` positions [m]; ``start_yaw``, ``goal_yaw`` [rad] or None.

    ``goal_yaw`` None: the robot ends facing along its path's last direction.
    """

    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    start_yaw: Optional[float] = None
    goal_yaw: Optional[float] = None
    nominal_speed: Optional[float] = None  # [m/s] this robot's references' speed; None: the scenario's


def task_speed(scenario: "Scenario", task: Optional[RobotTask]) -> float:
    """The speed [m/s] ``task``'s references are timed at: its own ``nominal_speed``, else the scenario's."""
    return scenario.nominal_speed if task is None or task.nominal_speed is None else task.nominal_speed


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. All lengths in metres, times in seconds, speeds in m/s."""

    name: str
    workspace: Workspace
    sample_time: float
    robot: RobotParams
    clearance: float
    nominal_speed: float
    obstacles: tuple[Obstacle, ...]
    robots: tuple[RobotTask, ...]
    disturbances: Disturbances = NONE
    source: str = "<memory>"
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    map_file: Optional[str] = None
    """The ``map`` YAML's resolved path, or None; its blocked cells are ``obstacles[map_from:]``."""
    map_from: Optional[int] = None
    occupancy: Optional[OccupancyMap] = field(default=None, compare=False, repr=False)

    @property
    def robot_names(self) -> list[str]:
        return [r.name for r in self.robots]

    @property
    def safety_radius(self) -> float:
        """Distance [m] the robot centre keeps from obstacles and walls: radius + clearance."""
        return self.robot.radius + self.clearance

    def task(self, name: str) -> RobotTask:
        """The mission of robot ``name`` (KeyError naming the known robots otherwise)."""
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(f"scenario {self.name!r} has no robot {name!r} (robots: {', '.join(self.robot_names)})")


def _is_number(value: Any) -> bool:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer too large for a float
        return False


class _Checker:
    """Collects problems while reading a parsed YAML document."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def add(self, message: str) -> None:
        self.problems.append(message)

    def mapping(self, value: Any, where: str, allowed: set[str], required: set[str] = frozenset()) -> Optional[dict]:
        if not isinstance(value, dict):
            self.add(f"{where}: must be a mapping, got {type(value).__name__}")
            return None
        meant = set()  # keys an unknown one is a likely typo of ('goall': 'goal'), not said missing as well
        for key in value:
            if key not in allowed:
                close = difflib.get_close_matches(str(key), sorted(set(allowed) - set(value)), n=1, cutoff=0.75)
                hint = f"did you mean {close[0]!r}? " if close else ""
                meant.update(close)
                self.add(f"{where}: unknown key {key!r} ({hint}allowed: {', '.join(sorted(allowed))})")
        for key in sorted(required):
            if key not in value and key not in meant:
                self.add(f"{where}: missing required key {key!r}")
        return value

    def number(self, value: Any, where: str, positive: bool = False, non_negative: bool = False) -> Optional[float]:
        if not _is_number(value):
            self.add(f"{where}: {number_message(value)}")
            return None
        x = float(value)
        if positive and x <= 0.0:
            self.add(f"{where}: must be > 0, got {x:g}")
            return None
        if non_negative and x < 0.0:
            self.add(f"{where}: must be >= 0, got {x:g}")
            return None
        return x

    def point(self, value: Any, where: str, allow_yaw: bool = False) -> Optional[tuple[float, ...]]:
        sizes = (2, 3) if allow_yaw else (2,)
        if isinstance(value, np.ndarray) and value.ndim == 1:  # (a scenario built in Python: as a list)
            value = value.tolist()
        if not isinstance(value, (list, tuple)) or len(value) not in sizes or not all(_is_number(v) for v in value):
            shape = "[x, y] or [x, y, yaw]" if allow_yaw else "[x, y]"
            hints = [f"[{i}] {text_number_hint(v)}" for i, v in enumerate(value) if text_number_hint(v)] \
                if isinstance(value, (list, tuple)) else []
            self.add(f"{where}: must be a list {shape} of finite numbers, got {value!r}"
                     + (f" ({'; '.join(hints)})" if hints else ""))
            return None
        if len(value) == 3 and yaw_problem(value[2]):
            self.add(f"{where}: {yaw_problem(value[2])}")
            return tuple(float(v) for v in value[:2])  # the position is still checked (walls, obstacles, others)
        return tuple(float(v) for v in value)


def _parse_obstacle(chk: _Checker, item: Any, where: str) -> Optional[Obstacle]:
    if not isinstance(item, dict):
        chk.add(f"{where}: must be a mapping with a 'type', got {type(item).__name__}")
        return None
    kind = item.get("type")
    if kind not in OBSTACLE_KEYS:
        chk.add(f"{where}: 'type' must be one of circle, rectangle, polygon, got {kind!r}")
        return None
    chk.mapping(item, where, OBSTACLE_KEYS[kind], OBSTACLE_KEYS[kind])
    if kind == "circle":
        center = chk.point(item.get("center"), f"{where}.center") if "center" in item else None
        radius = chk.number(item.get("radius"), f"{where}.radius", positive=True) if "radius" in item else None
        if center is None or radius is None:
            return None
        return Circle(center=(center[0], center[1]), radius=radius)
    if kind == "rectangle":
        lo = chk.point(item.get("min"), f"{where}.min") if "min" in item else None
        hi = chk.point(item.get("max"), f"{where}.max") if "max" in item else None
        if lo is None or hi is None:
            return None
        if not (hi[0] > lo[0] and hi[1] > lo[1]):
            chk.add(f"{where}: 'max' {list(hi)} must exceed 'min' {list(lo)} in x and y (non-positive size)")
            return None
        return Rectangle.from_corners((lo[0], lo[1]), (hi[0], hi[1]))
    verts_raw = item.get("vertices")
    if not isinstance(verts_raw, list) or len(verts_raw) < 3:
        chk.add(f"{where}.vertices: must be a list of at least 3 [x, y] points, got {verts_raw!r}")
        return None
    verts = [chk.point(v, f"{where}.vertices[{i}]") for i, v in enumerate(verts_raw)]
    if any(v is None for v in verts):
        return None
    seen_at: dict = {}
    for i, v in enumerate(verts):  # (a closed ring, as GeoJSON and shapely write one, repeats its first vertex)
        j = seen_at.setdefault((float(v[0]), float(v[1])), i)
        if j != i:
            ring = " (the ring closes by itself: leave the last one out)" if j == 0 and i == len(verts) - 1 else ""
            chk.add(f"{where}.vertices[{i}]: repeats vertices[{j}] {list(v)}; give each vertex once{ring}")
            return None
    poly = Polygon(vertices=tuple((v[0], v[1]) for v in verts))
    if _self_intersecting(poly):
        chk.add(f"{where}: polygon edges cross each other (vertices must trace a simple polygon)")
        return None
    if abs(poly.area()) <= 1e-12:
        chk.add(f"{where}: polygon has zero area (collinear or repeated vertices)")
        return None
    return poly


def _self_intersecting(poly: Polygon) -> bool:
    from mrnav_sim.model.geometry import segments_intersect

    v0, v1 = poly.edges()
    k = len(v0)
    for i in range(k):
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue  # neighbouring edges share a vertex
            if segments_intersect(v0[i], v1[i], v0[j], v1[j]):
                return True
    return False


def _parse_robot(chk: _Checker, value: Any) -> tuple[RobotParams, set]:
    """The ``robot:`` section ``value`` as RobotParams (the paper robot's values where a key is missing or refused)
    and the keys given but refused; its problems go to ``chk``."""
    rp = chk.mapping(value, "robot", set(ROBOT_PARAM_KEYS))
    values, refused = {}, set()
    for key in ROBOT_PARAM_KEYS:
        if rp is not None and key in rp:
            v = chk.number(rp[key], f"robot.{key}", positive=True)
            if v is not None:
                values[key] = v
            else:
                refused.add(key)
    return RobotParams(**{**RobotParams().__dict__, **values}), refused


def robot_unit_problems(robot: RobotParams) -> list[str]:
    """What in ``robot`` is no differential-drive robot in SI units (a length in centimetres, a speed in cm/s), one
    message each (``robot.<key>: ...``); empty when it is one. The scenario and the training config both refuse these."""
    out = []
    for key in ("radius", "wheel_radius", "wheel_base"):  # each one alone: a robot written in centimetres
        if getattr(robot, key) > MAX_ROBOT_SIZE_M:
            out.append(f"robot.{key}: {getattr(robot, key):g} m is more than {MAX_ROBOT_SIZE_M:g} m for a "
                       f"differential-drive robot (lengths are in metres: centimetres given for metres?)")
    if robot.max_wheel_speed > MAX_WHEEL_SPEED:
        out.append(f"robot.max_wheel_speed: {robot.max_wheel_speed:g} m/s is more than {MAX_WHEEL_SPEED:g} m/s "
                   f"(speeds are in m/s: cm/s given for m/s?)")
    if robot.radius > MAX_RADIUS_PER_WHEEL_BASE * robot.wheel_base:
        out.append(f"robot.radius: {robot.radius:g} m is more than {MAX_RADIUS_PER_WHEEL_BASE:g} times the wheel_base "
                   f"{robot.wheel_base:g} m (lengths are in metres: centimetres given for metres?)")
    return out


def parse_scenario(doc: Any, source: str = "<memory>") -> Scenario:
    """Validate a parsed YAML document and return a :class:`Scenario`.

    Raises
    ------
    ScenarioError
        Listing every problem found.
    """
    chk = _Checker()
    if doc is None:
        raise ScenarioError(source, ["the file is empty"])
    required = REQUIRED_TOP_KEYS - ({"workspace"} if isinstance(doc, dict) and "map" in doc else set())
    top = chk.mapping(doc, "scenario", TOP_KEYS, required)
    if top is None:
        raise ScenarioError(source, chk.problems)
    occupancy, map_file = _load_map(chk, top, source)

    name = top.get("name")
    if "name" in top and (not isinstance(name, str) or not name.strip()):
        chk.add(f"name: must be a non-empty string, got {name!r}")

    ws = None
    ws_raw = chk.mapping(top.get("workspace"), "workspace", set(WORKSPACE_KEYS), set(WORKSPACE_KEYS)) \
        if "workspace" in top else None
    if ws_raw is not None and all(k in ws_raw for k in WORKSPACE_KEYS):
        vals = [chk.number(ws_raw[k], f"workspace.{k}") for k in WORKSPACE_KEYS]
        if all(v is not None for v in vals):
            xmin, ymin, xmax, ymax = vals
            if xmax <= xmin or ymax <= ymin:
                chk.add(f"workspace: xmax > xmin and ymax > ymin required (non-positive size), got {ws_raw}")
            else:
                ws = Workspace(xmin, ymin, xmax, ymax)
    if "workspace" not in top and occupancy is not None:
        ws = Workspace(*occupancy.bounds)

    sample_time = chk.number(top.get("sample_time", 0.1), "sample_time", positive=True)
    if sample_time is not None and sample_time > MAX_SAMPLE_TIME:
        chk.add(f"sample_time: {sample_time:g} s is more than {MAX_SAMPLE_TIME:g} s, too long a control period "
                f"(the sample time T is in seconds, usually 0.01 to 0.2: milliseconds given for seconds?)")
    clearance = chk.number(top.get("clearance", 0.05), "clearance", non_negative=True)
    nominal_speed = chk.number(top.get("nominal_speed", 0.15), "nominal_speed", positive=True)

    # (refused_sizes: the robot's lengths given but refused, the defaults stand in for them)
    robot, refused_sizes = _parse_robot(chk, top["robot"]) if "robot" in top else (RobotParams(), set())
    for problem in robot_unit_problems(robot):
        chk.add(problem)
    if nominal_speed is not None and nominal_speed > robot.max_wheel_speed:
        chk.add(f"nominal_speed: {nominal_speed:g} m/s exceeds robot.max_wheel_speed {robot.max_wheel_speed:g} m/s")

    obstacles: list[Obstacle] = []
    obstacle_index: list[int] = []  # position of each parsed obstacle in the file's list
    obs_raw = top.get("obstacles", [])
    if obs_raw is None:
        obs_raw = []
    if not isinstance(obs_raw, list):
        chk.add(f"obstacles: must be a list, got {type(obs_raw).__name__}")
    else:
        for i, item in enumerate(obs_raw):
            ob = _parse_obstacle(chk, item, f"obstacles[{i}]")
            if ob is not None:
                obstacles.append(ob)
                obstacle_index.append(i)

    if ws is not None:
        for i, ob in zip(obstacle_index, obstacles):
            x0, y0, x1, y1 = ob.bounds()
            if x1 < ws.xmin or x0 > ws.xmax or y1 < ws.ymin or y0 > ws.ymax:
                chk.add(f"obstacles[{i}]: lies entirely outside the workspace {list(ws.bounds)} "
                        f"(all lengths are in metres)")
    map_from = len(obstacles) if occupancy is not None else None
    map_block = chk.number(top.get("map_block", DEFAULT_MAP_BLOCK), "map_block", non_negative=True)
    if "map_block" in top and "map" not in top:
        chk.add("map_block: given without a map")
    if map_block is not None and map_block > MAX_MAP_BLOCK:
        chk.add(f"map_block: {map_block:g} m is more than {MAX_MAP_BLOCK:g} m (blocks of the map's cells, in metres, "
                f"usually 0.1: centimetres given for metres?)")
        map_block = None
    if occupancy is not None and ws is not None and map_block is not None:  # its blocked cells, cut to the workspace
        for (x0, y0), (x1, y1) in occupancy.rectangles(map_block) + _outside(occupancy.bounds, ws):
            lo, hi = (max(x0, ws.xmin), max(y0, ws.ymin)), (min(x1, ws.xmax), min(y1, ws.ymax))
            if lo[0] < hi[0] and lo[1] < hi[1]:
                obstacles.append(Rectangle.from_corners(lo, hi))

    robots: list[RobotTask] = []
    indices: list[int] = []  # each robot's index in the file's list (named in messages where names repeat)
    robots_raw = top.get("robots")
    if "robots" in top:
        if not isinstance(robots_raw, list) or not robots_raw:
            chk.add(f"robots: must be a non-empty list, got {robots_raw!r}")
        else:
            seen: set[str] = set()
            for i, item in enumerate(robots_raw):
                where = f"robots[{i}]"
                r = chk.mapping(item, where, ROBOT_KEYS, REQUIRED_ROBOT_KEYS)
                if r is None:
                    continue
                rname = r.get("name")
                if "name" in r:
                    if isinstance(rname, str) and rname in seen:  # a bad name given twice is both
                        chk.add(f"{where}.name: duplicate robot name {rname!r}")
                    if not isinstance(rname, str) or not ROBOT_NAME_RE.match(rname):
                        chk.add(f"{where}.name: must be a ROS name (letter, then letters, digits, '_'), "
                                f"got {rname!r}")
                        if isinstance(rname, str):
                            seen.add(rname)
                        rname = None
                    elif len(rname) > MAX_ROBOT_NAME:
                        chk.add(f"{where}.name: {len(rname)} characters ({rname[:20]}...), more than "
                                f"{MAX_ROBOT_NAME}: the name prefixes every topic, action and node name of the robot, "
                                f"and the longest, /<name>/navigate_to_pose/_action/feedback, must stay within ROS's "
                                f"name limit (247 characters)")
                        seen.add(rname)
                        rname = None
                    else:
                        seen.add(rname)
                label = f"{where} ({rname})" if rname else where
                start = chk.point(r["start"], f"{label}.start", allow_yaw=True) if "start" in r else None
                goal = chk.point(r["goal"], f"{label}.goal", allow_yaw=True) if "goal" in r else None
                speed = None
                if "nominal_speed" in r:
                    speed = chk.number(r["nominal_speed"], f"{label}.nominal_speed", positive=True)
                    if speed is not None and speed > robot.max_wheel_speed:
                        chk.add(f"{label}.nominal_speed: {speed:g} m/s exceeds robot.max_wheel_speed "
                                f"{robot.max_wheel_speed:g} m/s")
                        speed = None
                if rname and start is not None and goal is not None:
                    robots.append(RobotTask(name=rname, start=(start[0], start[1]), goal=(goal[0], goal[1]),
                                            start_yaw=start[2] if len(start) == 3 else None,
                                            goal_yaw=goal[2] if len(goal) == 3 else None, nominal_speed=speed))
                    indices.append(i)

    # a robot whose size was refused above (centimetres given for metres) is not measured against walls, obstacles and
    # the other robots: each place would fail by its size, one knock-on message per start and goal
    sized = all(getattr(robot, key) <= MAX_ROBOT_SIZE_M for key in ("radius", "wheel_radius", "wheel_base"))
    margin = robot.radius + clearance if clearance is not None and sized else None
    # a radius refused above (-0.15) is not measured with the default's: only a start or goal inside an obstacle is
    # named then (it read "closer than radius + clearance = 0.200 m", a radius the file does not have)
    unsized = "radius" in refused_sizes
    if unsized and margin is not None:
        margin = 0.0
    too_close = "" if unsized else ", closer than radius + clearance = {:.3f} m"
    names = [r.name for r in robots]
    # a robot as the messages below name it: by its name, with its index where another robot has the same name
    tags = [n if names.count(n) == 1 else f"{n} (robots[{k}])" for n, k in zip(names, indices)]
    for r, tag in zip(robots, tags):
        for label, p in (("start", r.start), ("goal", r.goal)):
            pt = np.asarray([p])
            if ws is not None:
                wall = float(wall_distance(ws.bounds, pt)[0])
                if wall < 0.0:
                    hint = f" (the map spans {[round(v, 3) for v in occupancy.bounds]}; without a workspace the map's " \
                        f"extent is the workspace)" if occupancy is not None and "workspace" in top else ""
                    chk.add(f"robot {tag}: {label} {list(p)} is outside the workspace {list(ws.bounds)}{hint}")
                    if occupancy is not None:  # (not outside the map as well: one problem, one message)
                        continue
                elif margin is not None and wall < margin:
                    chk.add(f"robot {tag}: {label} {list(p)} is {wall:.3f} m from a wall, closer than "
                            f"radius + clearance = {margin:.3f} m")  # (never with margin 0: wall < 0 is outside)
            if occupancy is not None and float(wall_distance(occupancy.bounds, pt)[0]) < 0.0:
                chk.add(f"robot {tag}: {label} {list(p)} is outside the map's extent "
                        f"{[round(v, 3) for v in occupancy.bounds]}: unknown space, blocked")
                continue
            if obstacles and margin is not None:
                k, d = nearest_obstacle(obstacles, pt)
                if d < margin:
                    index = obstacle_index[k] if k < len(obstacle_index) else None
                    cell = occupancy.value_at(*p) if index is None and occupancy is not None and d < 0 else None
                    there = {100: " (an occupied cell)", -1: " (an unknown cell)", 0: " (a free cell in a block with "
                             "blocked ones)"}.get(cell, "")
                    chk.add(f"robot {tag}: {label} {list(p)} is {obstacle_phrase(obstacles, k, d, index, map_from)}"
                            f"{there}{too_close.format(margin)}")
    if sample_time is not None:  # a reference too long to sample (F1: a unit slip in T or a speed)
        for r, tag in zip(robots, tags):
            speed = r.nominal_speed if r.nominal_speed is not None else nominal_speed
            if speed is None:
                continue
            distance = math.dist(r.start, r.goal)
            samples = distance / (speed * sample_time)
            if samples > MAX_REFERENCE_SAMPLES:
                own = "its nominal_speed" if r.nominal_speed is not None else "nominal_speed"
                chk.add(f"robot {tag}: the straight line from start to goal, {distance:.3f} m at {own} {speed:g} m/s "
                        f"with sample_time T = {sample_time:g} s, already needs {samples:.3g} reference samples, more "
                        f"than {MAX_REFERENCE_SAMPLES:,} (T is in seconds, usually 0.01 to 0.2, and speeds in m/s: "
                        f"raise T or the speed)")
    if clearance is not None and clearance >= CLEARANCE_HINT_M and any("radius + clearance" in p for p in chk.problems):
        chk.add(f"clearance: {clearance:g} m, which the starts and goals above fail by, is a metre or more "
                f"(lengths are in metres: centimetres given for metres?)")
    # Starts pairwise, and goals pairwise, keep two radii + clearance (the robots stand there together).
    # A goal may coincide with another robot's start (swaps, rotations, queues): the planner times them.
    apart = 2.0 * robot.radius + (clearance if clearance is not None else 0.0) if sized and not unsized else 0.0
    for i in range(len(robots)):
        for j in range(i + 1, len(robots)):
            a, b = robots[i], robots[j]
            for label in ("start", "goal"):
                pa, pb = getattr(a, label), getattr(b, label)
                dist = math.dist(pa, pb)
                if dist < 1e-9:  # (one place given twice: said so, not as a distance)
                    chk.add(f"robots {tags[i]} and {tags[j]}: the same {label} ({pa[0]:g}, {pa[1]:g}); each robot "
                            f"needs its own, two radii + clearance = {apart:.3f} m apart")
                elif dist < apart - 1e-9:
                    chk.add(f"robots {tags[i]} and {tags[j]}: {label}s are {dist:.3f} m apart, closer than "
                            f"two radii + clearance = {apart:.3f} m")

    disturbances, problems = parse_disturbances(top.get("disturbances"))
    for problem in problems:
        chk.add(problem)

    if chk.problems:
        raise ScenarioError(source, chk.problems)
    return Scenario(name=name.strip(), workspace=ws, sample_time=sample_time, robot=robot, clearance=clearance,
                    nominal_speed=nominal_speed, obstacles=tuple(obstacles), robots=tuple(robots),
                    disturbances=disturbances, source=source, raw=doc, map_file=map_file, map_from=map_from,
                    occupancy=occupancy)


def _outside(inner: tuple, ws: Workspace) -> list:
    """The parts of the workspace beyond the map's extent ``inner`` (xmin, ymin, xmax, ymax) [m], as rectangles
    ``((x0, y0), (x1, y1))``: unknown space, blocked like the map's unknown cells."""
    x0, y0, x1, y1 = inner
    return [((ws.xmin, ws.ymin), (x0, ws.ymax)), ((x1, ws.ymin), (ws.xmax, ws.ymax)),
            ((max(x0, ws.xmin), ws.ymin), (min(x1, ws.xmax), y0)), ((max(x0, ws.xmin), y1), (min(x1, ws.xmax), ws.ymax))]


def _load_map(chk: _Checker, top: dict, source: str) -> tuple:
    """(OccupancyMap or None, its resolved path or None) of the scenario's ``map`` key (relative to the scenario
    file's folder); problems go to ``chk``."""
    if "map" not in top:
        return None, None
    value = top["map"]
    if not isinstance(value, str) or not value.strip():
        chk.add(f"map: must be the path of a map YAML (map_server format), got {value!r}")
        return None, None
    path = Path(value)
    if not path.is_absolute() and source != "<memory>":
        path = Path(source).parent / path
    path = path.resolve()
    try:
        return load_map(path), str(path)
    except MapError as exc:
        for problem in exc.problems:
            chk.add(f"map ({path}): {problem}")
        return None, None


def with_map_in(scenario: Scenario, folder: Path) -> dict:
    """The scenario's document for a copy written into ``folder`` (a run's ``scenario.yaml``): its map, if any, copied
    beside it (``folder/map.yaml`` and its image) and named relatively, so that the nodes still read a map (and
    publish ``/map``) and the run folder needs nothing from outside."""
    doc = dict(scenario.raw)
    if scenario.map_file is not None:
        from mrnav_sim.model.occupancy_map import copy_map

        here = Path(folder).resolve() / "map.yaml"  # (the map is there already: a run in the scenario's own folder)
        doc["map"] = "map.yaml" if here == Path(scenario.map_file) else copy_map(scenario.map_file, Path(folder)).name
        if "workspace" not in doc:  # the same workspace as read (the map's extent)
            ws = scenario.workspace
            doc["workspace"] = {"xmin": ws.xmin, "ymin": ws.ymin, "xmax": ws.xmax, "ymax": ws.ymax}
    return doc


def self_contained(scenario: Scenario) -> dict:
    """The scenario's document with its ``map`` written out: the workspace and the map's blocked cells as
    rectangle obstacles after the file's own, so that a copy (a run's ``scenario.yaml``, a bag) reads the same
    scenario without the map files. Without a map, the document as read."""
    doc = dict(scenario.raw)
    if scenario.map_file is None:
        return doc
    doc.pop("map")
    doc.pop("map_block", None)
    ws = scenario.workspace
    doc["workspace"] = {"xmin": ws.xmin, "ymin": ws.ymin, "xmax": ws.xmax, "ymax": ws.ymax}
    cells = [{"type": "rectangle", "min": [float(v) for v in ob.lo], "max": [float(v) for v in ob.hi]}
             for ob in scenario.obstacles[scenario.map_from:]]
    doc["obstacles"] = list(doc.get("obstacles") or []) + cells
    return doc


def read_robot(path: str | Path) -> RobotParams:
    """The ``robot:`` section of the YAML file ``path`` (a scenario's or a training config's: ``radius``,
    ``wheel_radius``, ``wheel_base``, ``max_wheel_speed`` [m, m/s], the missing ones the paper robot's), checked as a
    scenario checks it. Raises ValueError naming every problem (no file, no section, a bad or unit-slipped value)."""
    p = Path(path)
    try:
        doc = load_yaml(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: malformed YAML: {exc}") from None
    section = doc.get("robot") if isinstance(doc, dict) else None
    if not isinstance(section, dict):
        raise ValueError(f"{path}: no 'robot:' mapping (a scenario's or a training config's robot section: "
                         f"{', '.join(ROBOT_PARAM_KEYS)})")
    chk = _Checker()
    robot, _ = _parse_robot(chk, section)
    problems = chk.problems + robot_unit_problems(robot)
    if problems:
        raise ValueError(f"{path}: " + "; ".join(problems))
    return robot


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file.

    Raises
    ------
    ScenarioError
        For a missing, unreadable, empty or malformed file, or any schema problem.
    """
    p = Path(path)
    source = str(p)
    text, problem = read_text(p)
    if problem:
        raise ScenarioError(source, [problem])
    if not text.strip():
        raise ScenarioError(source, ["the file is empty"])
    return _parse_text(source, text)


@functools.lru_cache(maxsize=8)
def _parse_text(source: str, text: str) -> Scenario:
    """Parse and validate a scenario text (cached: every node of a composed process reads the same file;
    a 100-robot scenario parsed 100 times took most of the container's start)."""
    try:
        doc = load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ScenarioError(source, [f"malformed YAML{where}: {problem}"]) from None
    return parse_scenario(doc, source)
