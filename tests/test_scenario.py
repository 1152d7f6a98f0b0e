"""Scenario schema validation (mrnav_sim.model.scenario): the paper scenario loads, and every problem is named."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mrnav_sim.model.geometry import Circle, Polygon, Rectangle
from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.model.scenario import ScenarioError, load_scenario, parse_scenario

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "config" / "paper_three_robots.yaml"
MARGIN = "radius + clearance = 0.200 m"  # default robot radius 0.15 m + default clearance 0.05 m


def valid_doc() -> dict:
    """A valid two-robot scenario in a 10 m x 10 m workspace with three obstacles well clear of every task."""
    return {
        "name": "two-robots",
        "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 10.0},
        "obstacles": [
            {"type": "circle", "center": [5.0, 5.0], "radius": 1.0},
            {"type": "rectangle", "min": [6.0, 2.0], "max": [7.0, 3.0]},
            {"type": "polygon", "vertices": [[2.0, 6.0], [3.0, 6.0], [2.5, 7.0]]},
        ],
        "robots": [
            {"name": "a", "start": [1.0, 1.0], "goal": [9.0, 9.0]},
            {"name": "b", "start": [1.0, 9.0], "goal": [9.0, 1.0]},
        ],
    }


def problems_of(doc) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    return info.value.problems


def file_problems(path: Path) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    return info.value.problems


# --------------------------------------------------------------------------- valid scenarios
def test_paper_scenario_loads_with_three_robots_and_seven_obstacles():
    sc = load_scenario(PAPER)
    assert sc.name == "paper-three-robots"
    assert sc.robot_names == ["robot1", "robot2", "robot3"]
    assert len(sc.obstacles) == 7
    kinds = [type(o) for o in sc.obstacles]
    assert kinds.count(Circle) == 3 and kinds.count(Rectangle) == 2 and kinds.count(Polygon) == 2
    assert sc.workspace.bounds == (0.0, 0.0, 7.0, 7.0)
    assert sc.sample_time == 0.1
    assert sc.robot == RobotParams(wheel_base=0.2, wheel_radius=0.075, max_wheel_speed=1.0, radius=0.15)
    assert sc.safety_radius == pytest.approx(0.2)
    assert sc.task("robot1").start == (0.5, 4.6) and sc.task("robot1").goal == (5.9, 1.1)
    assert all(r.start_yaw is None for r in sc.robots)
    assert sc.source == str(PAPER)


def test_valid_dict_gets_the_documented_defaults_and_optional_start_yaw():
    doc = valid_doc()
    doc["robots"][0]["start"] = [1.0, 1.0, 0.5]
    sc = parse_scenario(doc)
    assert sc.sample_time == 0.1 and sc.clearance == 0.05 and sc.nominal_speed == 0.15
    assert sc.robot == RobotParams()
    assert sc.task("a").start == (1.0, 1.0) and sc.task("a").start_yaw == 0.5
    assert sc.task("b").start_yaw is None
    assert sc.task("a").goal_yaw is None and sc.task("b").goal_yaw is None
    with pytest.raises(KeyError, match="no robot 'c'"):
        sc.task("c")


def test_optional_goal_yaw_is_read_beside_the_goal():
    doc = valid_doc()
    doc["robots"][1]["goal"] = [9.0, 1.0, -1.5]
    sc = parse_scenario(doc)
    assert sc.task("b").goal == (9.0, 1.0) and sc.task("b").goal_yaw == -1.5
    assert sc.task("a").goal_yaw is None


def test_a_robots_own_speed_is_read_and_checked_against_the_wheel_limit():
    from mrnav_sim.model.scenario import task_speed

    doc = valid_doc()
    doc["robots"][1]["nominal_speed"] = 0.4
    scn = parse_scenario(doc)
    assert scn.task("a").nominal_speed is None and task_speed(scn, scn.task("a")) == 0.15  # the scenario's
    assert task_speed(scn, scn.task("b")) == 0.4
    doc["robots"][0]["nominal_speed"] = 1.5
    doc["robots"][1]["nominal_speed"] = -0.1
    assert problems_of(doc) == ["robots[0] (a).nominal_speed: 1.5 m/s exceeds robot.max_wheel_speed 1 m/s",
                                "robots[1] (b).nominal_speed: must be > 0, got -0.1"]


def test_null_obstacles_means_none():
    doc = valid_doc()
    doc["obstacles"] = None
    assert parse_scenario(doc).obstacles == ()


# --------------------------------------------------------------------------- unknown keys
@pytest.mark.parametrize("where, edit, message", [
    ("top level", lambda d: d.update(extra=1),
     "scenario: unknown key 'extra' (allowed: clearance, disturbances, map, map_block, name, nominal_speed, obstacles, robot, "
     "robots, sample_time, workspace)"),
    ("workspace", lambda d: d["workspace"].update(zmax=3.0),
     "workspace: unknown key 'zmax' (allowed: xmax, xmin, ymax, ymin)"),
    ("robot", lambda d: d.update(robot={"radius": 0.1, "mass": 3.0}),
     "robot: unknown key 'mass' (allowed: max_wheel_speed, radius, wheel_base, wheel_radius)"),
    ("obstacle", lambda d: d["obstacles"][0].update(color="red"),
     "obstacles[0]: unknown key 'color' (allowed: center, radius, type)"),
    ("robot entry", lambda d: d["robots"][1].update(speed=1.0),
     "robots[1]: unknown key 'speed' (allowed: goal, name, nominal_speed, start)"),
])
def test_unknown_key_is_named(where, edit, message):
    doc = valid_doc()
    edit(doc)
    assert problems_of(doc) == [message]


def test_a_misspelt_key_is_named_with_its_likely_meaning_and_not_said_missing_too():
    """A user's ``clearence`` and a robot's ``goall`` listed the allowed keys but suggested none; the robot's also said
    ``missing required key 'goal'``, a second message for one typo. A key far from every allowed one gets no guess."""
    doc = valid_doc()
    doc["clearence"] = doc.pop("clearance", 0.05)
    doc["robots"][0]["goall"] = doc["robots"][0].pop("goal")
    doc["robots"][1]["colour"] = "red"
    assert problems_of(doc) == [
        "scenario: unknown key 'clearence' (did you mean 'clearance'? allowed: clearance, disturbances, map, map_block, "
        "name, nominal_speed, obstacles, robot, robots, sample_time, workspace)",
        "robots[0]: unknown key 'goall' (did you mean 'goal'? allowed: goal, name, nominal_speed, start)",
        "robots[1]: unknown key 'colour' (allowed: goal, name, nominal_speed, start)",
    ]
    # a key given right is never guessed for a typo (both start and strat: the typo has no guess)
    doc = valid_doc()
    doc["robots"][0]["strat"] = [1.0, 1.0]
    assert problems_of(doc) == ["robots[0]: unknown key 'strat' (allowed: goal, name, nominal_speed, start)"]


def test_a_refused_radius_is_not_measured_with_the_default_one():
    """``radius: -0.15`` was refused, and a goal in an obstacle was then said to be "closer than radius + clearance =
    0.200 m", the default radius's figure. Only a start or goal inside an obstacle is named then, without a figure."""
    doc = valid_doc()
    doc["robot"] = {"radius": -0.15}
    c = doc["obstacles"][0]
    doc["robots"][0]["goal"] = list(c["center"])  # inside it
    doc["robots"][1]["goal"] = [c["center"][0] + c["radius"] + 0.05, c["center"][1]]  # 5 cm off it: no radius to judge
    got = problems_of(doc)
    assert got[0] == "robot.radius: must be > 0, got -0.15"
    assert len(got) == 2 and "goal" in got[1] and "inside obstacles[0]" in got[1] and "radius + clearance" not in got[1]


def test_missing_required_keys_are_named():
    assert problems_of({"name": "x"}) == ["scenario: missing required key 'robots'",
                                          "scenario: missing required key 'workspace'"]
    doc = valid_doc()
    del doc["obstacles"][0]["center"]
    del doc["robots"][0]["goal"]
    assert problems_of(doc) == ["obstacles[0]: missing required key 'center'", "robots[0]: missing required key 'goal'"]


# --------------------------------------------------------------------------- wrong types
@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(name=3), "name: must be a non-empty string, got 3"),
    (lambda d: d.update(name="  "), "name: must be a non-empty string, got '  '"),
    (lambda d: d.update(sample_time="fast"), "sample_time: must be a finite number, got 'fast'"),
    (lambda d: d.update(clearance=True), "clearance: must be a finite number, got True"),
    (lambda d: d.update(nominal_speed=float("nan")), "nominal_speed: must be a finite number, got nan"),
    (lambda d: d["workspace"].update(xmin="0"),
     "workspace.xmin: '0' is read as text, not a number: write it as 0, unquoted"),
    (lambda d: d["workspace"].update(xmin="zero"), "workspace.xmin: must be a finite number, got 'zero'"),
    (lambda d: d.update(workspace=[0, 0, 10, 10]), "workspace: must be a mapping, got list"),
    (lambda d: d.update(robot=[0.15]), "robot: must be a mapping, got list"),
    (lambda d: d.update(robot={"wheel_base": "wide"}), "robot.wheel_base: must be a finite number, got 'wide'"),
    (lambda d: d.update(obstacles={"a": 1}), "obstacles: must be a list, got dict"),
    (lambda d: d["obstacles"].append(3), "obstacles[3]: must be a mapping with a 'type', got int"),
    (lambda d: d["obstacles"].append({"type": "hexagon"}),
     "obstacles[3]: 'type' must be one of circle, rectangle, polygon, got 'hexagon'"),
    (lambda d: d["obstacles"][0].update(center=[5.0]),
     "obstacles[0].center: must be a list [x, y] of finite numbers, got [5.0]"),
    (lambda d: d["obstacles"][2].update(vertices=[[0, 0], [1, 1]]),
     "obstacles[2].vertices: must be a list of at least 3 [x, y] points, got [[0, 0], [1, 1]]"),
    (lambda d: d.update(robots={"a": 1}), "robots: must be a non-empty list, got {'a': 1}"),
    (lambda d: d.update(robots=[]), "robots: must be a non-empty list, got []"),
    (lambda d: d["robots"].append(3), "robots[2]: must be a mapping, got int"),
    (lambda d: d["robots"][0].update(start=[1, "a"]),
     "robots[0] (a).start: must be a list [x, y] or [x, y, yaw] of finite numbers, got [1, 'a']"),
    (lambda d: d["robots"][0].update(start=[1, 1, 0.5, 3]),
     "robots[0] (a).start: must be a list [x, y] or [x, y, yaw] of finite numbers, got [1, 1, 0.5, 3]"),
    (lambda d: d["robots"][0].update(goal=[9, 9, 0.0, 1.0]),
     "robots[0] (a).goal: must be a list [x, y] or [x, y, yaw] of finite numbers, got [9, 9, 0.0, 1.0]"),
    (lambda d: d["robots"][0].update(goal=[True, 9]),
     "robots[0] (a).goal: must be a list [x, y] or [x, y, yaw] of finite numbers, got [True, 9]"),
    (lambda d: d["robots"][0].update(name="1bad"),
     "robots[0].name: must be a ROS name (letter, then letters, digits, '_'), got '1bad'"),
])
def test_wrong_type_is_named(edit, message):
    doc = valid_doc()
    edit(doc)
    assert problems_of(doc) == [message]


def test_a_non_mapping_document_is_refused():
    assert problems_of([1, 2]) == ["scenario: must be a mapping, got list"]
    assert problems_of(None) == ["the file is empty"]


def test_a_sample_time_in_milliseconds_is_a_scenario_problem_not_a_no_path():
    doc = valid_doc()
    doc["sample_time"] = 100
    assert problems_of(doc) == ["sample_time: 100 s is more than 1 s, too long a control period (the sample time T "
                                "is in seconds, usually 0.01 to 0.2: milliseconds given for seconds?)"]
    doc["sample_time"] = 1.0
    assert parse_scenario(doc).sample_time == 1.0


def test_a_yaw_beyond_a_full_turn_is_refused_as_degrees_given_for_radians():
    doc = valid_doc()
    doc["robots"][0]["start"] = [1.0, 1.0, 90]
    doc["robots"][1]["goal"] = [9.0, 1.0, -7.0]
    assert problems_of(doc) == [
        "robots[0] (a).start: yaw 90 rad is more than a full turn (the yaw is in radians, within [-2 pi, 2 pi]: degrees "
        "given for radians?)",
        "robots[1] (b).goal: yaw -7 rad is more than a full turn (the yaw is in radians, within [-2 pi, 2 pi]: degrees "
        "given for radians?)"]
    doc["robots"][0]["start"] = [1.0, 1.0, -6.28]
    doc["robots"][1]["goal"] = [9.0, 1.0, 3.5]
    sc = parse_scenario(doc)
    assert sc.robots[1].goal_yaw == 3.5
    # a full turn rounded up (2 pi to four decimals) is a full turn, not degrees; a little more is refused
    doc["robots"][1]["goal"] = [9.0, 1.0, 6.2832]
    assert parse_scenario(doc).robots[1].goal_yaw == 6.2832
    doc["robots"][1]["goal"] = [9.0, 1.0, -6.3]
    assert problems_of(doc) == ["robots[1] (b).goal: yaw -6.3 rad is more than a full turn (the yaw is in radians, "
                                "within [-2 pi, 2 pi]: degrees given for radians?)"]
    doc["robots"][1]["goal"] = [9.0, 1.0, 3.5]
    # a yaw in degrees no longer hides the same robot's start inside an obstacle until the next run
    doc["robots"][0]["start"] = [5.0, 5.0]
    doc["robots"][0]["goal"] = [9.0, 9.0, 90]
    problems = problems_of(doc)
    assert len(problems) == 2 and problems[0].startswith("robots[0] (a).goal: yaw 90 rad")
    assert "robot a: start [5.0, 5.0] is inside obstacles[0]" in problems[1], problems


def test_huge_integer_is_a_scenario_problem_not_a_crash():
    # Regression: float(10**400) raises OverflowError, which once escaped instead of a ScenarioError.
    doc = valid_doc()
    doc["sample_time"] = 10 ** 400
    assert problems_of(doc) == [f"sample_time: must be a finite number, got {10 ** 400!r}"]


# --------------------------------------------------------------------------- non-positive sizes
@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(sample_time=0), "sample_time: must be > 0, got 0"),
    (lambda d: d.update(sample_time=-0.1), "sample_time: must be > 0, got -0.1"),
    (lambda d: d.update(nominal_speed=0.0), "nominal_speed: must be > 0, got 0"),
    (lambda d: d.update(clearance=-0.1), "clearance: must be >= 0, got -0.1"),
    (lambda d: d.update(robot={"radius": -1}), "robot.radius: must be > 0, got -1"),
    (lambda d: d.update(robot={"max_wheel_speed": 0}), "robot.max_wheel_speed: must be > 0, got 0"),
    (lambda d: d["workspace"].update(xmax=0.0),
     "workspace: xmax > xmin and ymax > ymin required (non-positive size), got "
     "{'xmin': 0.0, 'ymin': 0.0, 'xmax': 0.0, 'ymax': 10.0}"),
    (lambda d: d["obstacles"][0].update(radius=0), "obstacles[0].radius: must be > 0, got 0"),
    (lambda d: d["obstacles"][1].update(max=[7.0, 2.0]),
     "obstacles[1]: 'max' [7.0, 2.0] must exceed 'min' [6.0, 2.0] in x and y (non-positive size)"),
    (lambda d: d["obstacles"][2].update(vertices=[[2, 6], [3, 7], [4, 8]]),
     "obstacles[2]: polygon has zero area (collinear or repeated vertices)"),
])
def test_non_positive_size_is_named(edit, message):
    doc = valid_doc()
    edit(doc)
    assert problems_of(doc) == [message]


def test_self_intersecting_polygon_is_refused():
    doc = valid_doc()
    # Edges (3, 3)-(7, 7) and (7, 3)-(3, 4) cross at (3.8, 3.8); shoelace area -6, so not "zero area".
    doc["obstacles"][2]["vertices"] = [[3, 3], [7, 7], [7, 3], [3, 4]]
    assert problems_of(doc) == [
        "obstacles[2]: polygon edges cross each other (vertices must trace a simple polygon)"]


def test_nominal_speed_above_wheel_limit_is_refused():
    doc = valid_doc()
    doc["nominal_speed"] = 2.0
    assert problems_of(doc) == ["nominal_speed: 2 m/s exceeds robot.max_wheel_speed 1 m/s"]


# --------------------------------------------------------------------------- placement of starts and goals
def test_start_or_goal_outside_the_workspace():
    doc = valid_doc()
    doc["robots"][0]["start"] = [11.0, 1.0]
    doc["robots"][1]["goal"] = [9.0, -1.0]
    assert problems_of(doc) == [
        "robot a: start [11.0, 1.0] is outside the workspace [0.0, 0.0, 10.0, 10.0]",
        "robot b: goal [9.0, -1.0] is outside the workspace [0.0, 0.0, 10.0, 10.0]",
    ]


def test_start_or_goal_too_close_to_a_wall():
    doc = valid_doc()
    doc["robots"][0]["start"] = [0.1, 5.0]   # 0.1 m from x = 0
    doc["robots"][1]["goal"] = [9.0, 9.85]   # 0.15 m from y = 10
    assert problems_of(doc) == [
        f"robot a: start [0.1, 5.0] is 0.100 m from a wall, closer than {MARGIN}",
        f"robot b: goal [9.0, 9.85] is 0.150 m from a wall, closer than {MARGIN}",
    ]


def test_start_or_goal_inside_or_too_close_to_an_obstacle():
    doc = valid_doc()
    doc["robots"][0]["goal"] = [5.0, 6.1]    # 0.1 m outside the circle of radius 1 at (5, 5)
    doc["robots"][1]["goal"] = [5.0, 5.0]    # the circle's centre
    doc["robots"][1]["start"] = [6.5, 1.9]   # 0.1 m below the rectangle [6, 7] x [2, 3]
    assert problems_of(doc) == [
        f"robot a: goal [5.0, 6.1] is 0.100 m from obstacles[0] (a circle), closer than {MARGIN}",
        f"robot b: start [6.5, 1.9] is 0.100 m from obstacles[1] (a rectangle), closer than {MARGIN}",
        f"robot b: goal [5.0, 5.0] is inside obstacles[0] (a circle), closer than {MARGIN}",
    ]


def test_start_inside_a_polygon_obstacle():
    doc = valid_doc()
    doc["robots"][0]["start"] = [2.5, 6.5]   # inside the triangle (2, 6), (3, 6), (2.5, 7)
    assert problems_of(doc) == [f"robot a: start [2.5, 6.5] is inside obstacles[2] (a polygon), closer than {MARGIN}"]


def test_clearance_and_radius_set_the_margin():
    doc = valid_doc()
    doc["robot"] = {"radius": 0.3}
    doc["clearance"] = 0.2
    doc["robots"][0]["start"] = [0.4, 5.0]   # fine with the default margin 0.2 m, not with 0.5 m
    assert problems_of(doc) == [
        "robot a: start [0.4, 5.0] is 0.400 m from a wall, closer than radius + clearance = 0.500 m"]


def test_two_robots_starts_or_goals_closer_than_two_radii_plus_clearance():
    doc = valid_doc()
    doc["robots"][1]["start"] = [1.2, 1.1]   # hypot(0.2, 0.1) = 0.224 m from robot a's start
    doc["robots"][1]["goal"] = [9.1, 9.0]    # 0.1 m from robot a's goal
    assert problems_of(doc) == [
        "robots a and b: starts are 0.224 m apart, closer than two radii + clearance = 0.350 m",
        "robots a and b: goals are 0.100 m apart, closer than two radii + clearance = 0.350 m",
    ]
    doc["robots"][1]["start"] = [1.32, 1.0]  # 0.32 m: two radii but not the clearance
    doc["robots"][1]["goal"] = [9.0, 9.0]
    assert problems_of(doc)[0].startswith("robots a and b: starts are 0.320 m apart")
    # Exactly two radii + clearance apart is allowed.
    doc = valid_doc()
    doc["robots"][1]["start"] = [1.35, 1.0]
    doc["robots"][1]["goal"] = [1.35, 2.0]
    assert parse_scenario(doc).task("b").start == (1.35, 1.0)


def test_a_goal_may_be_another_robots_start():
    # Swaps, rotations and queues: goals on other robots' starts are ordinary multi-robot tasks.
    doc = valid_doc()
    a, b = doc["robots"][0], doc["robots"][1]
    b["start"], b["goal"] = list(a["goal"]), list(a["start"])
    scn = parse_scenario(doc)
    assert scn.task("b").goal == scn.task("a").start and scn.task("a").goal == scn.task("b").start


def test_duplicate_robot_names():
    doc = valid_doc()
    doc["robots"][1]["name"] = "a"
    assert problems_of(doc) == ["robots[1].name: duplicate robot name 'a'"]
    # a further problem of either names it by its index too ("robots a and a" said neither which)
    doc["robots"][1]["goal"] = list(doc["robots"][0]["goal"])
    got = problems_of(doc)
    assert got[0] == "robots[1].name: duplicate robot name 'a'"
    assert got[1].startswith("robots a (robots[0]) and a (robots[1]): the same goal ("), got


# --------------------------------------------------------------------------- files
def test_malformed_yaml_reports_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\n  bad: : :\n")
    assert file_problems(path) == ["malformed YAML at line 2, column 6: mapping values are not allowed here"]
    path.write_text("name: x\nworkspace: {xmin: 0, ymin: 0, xmax: 5, ymax: 5}\nrobots:\n\t- a\n")
    (problem,) = file_problems(path)
    assert problem.startswith("malformed YAML at line 4, column 1: ") and "'\\t'" in problem


@pytest.mark.parametrize("text", ["", "   \n\n", "# only a comment\n"], ids=["empty", "blank", "comment"])
def test_empty_file(tmp_path, text):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    assert file_problems(path) == ["the file is empty"]


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    assert file_problems(path) == ["file not found"]
    with pytest.raises(ScenarioError, match=r"invalid scenario .*nope\.yaml:\n  - file not found"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match=r"  - is an empty path; give a file name"):  # (was: 'a directory')
        load_scenario("")


def test_valid_file_round_trips_through_yaml(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump(valid_doc()))
    sc = load_scenario(path)
    assert sc.robot_names == ["a", "b"] and len(sc.obstacles) == 3 and sc.source == str(path)
    assert sc == parse_scenario(valid_doc(), source=str(path))


# --------------------------------------------------------------------------- many problems at once
def test_several_problems_are_all_reported_in_one_error(tmp_path):
    doc = valid_doc()
    doc["extra"] = 1
    doc["sample_time"] = 0
    doc["robot"] = {"radius": 0.15, "mass": 2}
    doc["obstacles"][0]["radius"] = -1
    doc["robots"][0]["start"] = [11.0, 1.0]
    doc["robots"][1]["name"] = "a"
    expected = [
        "scenario: unknown key 'extra' (allowed: clearance, disturbances, map, map_block, name, nominal_speed, obstacles, robot, "
        "robots, sample_time, workspace)",
        "sample_time: must be > 0, got 0",
        "robot: unknown key 'mass' (allowed: max_wheel_speed, radius, wheel_base, wheel_radius)",
        "obstacles[0].radius: must be > 0, got -1",
        "robots[1].name: duplicate robot name 'a'",
        "robot a (robots[0]): start [11.0, 1.0] is outside the workspace [0.0, 0.0, 10.0, 10.0]",
    ]
    assert problems_of(doc) == expected
    path = tmp_path / "many.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.problems == expected
    text = str(info.value)
    assert text.startswith(f"invalid scenario {path}:\n")
    assert all(f"  - {p}" in text for p in expected)


def test_robot_overlap_is_reported_even_when_the_workspace_is_invalid():
    # Regression: an invalid workspace once hid the robot-pair and obstacle checks.
    doc = valid_doc()
    doc["workspace"]["xmax"] = 0.0
    doc["robots"][1]["start"] = [1.0, 1.0]   # same start as robot a
    assert problems_of(doc) == [
        "workspace: xmax > xmin and ymax > ymin required (non-positive size), got "
        "{'xmin': 0.0, 'ymin': 0.0, 'xmax': 0.0, 'ymax': 10.0}",
        "robots a and b: the same start (1, 1); each robot needs its own, two radii + clearance = 0.350 m apart",
    ]


def test_obstacle_outside_the_workspace_is_refused():
    # A classic unit slip: an obstacle given in centimetres lands far outside a workspace in metres.
    doc = valid_doc()
    doc["obstacles"] = [{"type": "circle", "center": [320.0, 285.0], "radius": 55.0}]
    problems = problems_of(doc)
    assert len(problems) == 1 and "obstacles[0]: lies entirely outside the workspace" in problems[0]


def test_bow_tie_polygon_is_reported_as_crossing_edges():
    doc = valid_doc()
    doc["obstacles"] = [{"type": "polygon", "vertices": [[4.0, 4.0], [6.0, 6.0], [6.0, 4.0], [4.0, 6.0]]}]
    assert problems_of(doc) == ["obstacles[0]: polygon edges cross each other (vertices must trace a simple "
                                "polygon)"]


def test_a_closed_ring_or_a_repeated_vertex_is_named_as_such():
    """GeoJSON and shapely close a polygon's ring by repeating its first vertex; that read as 'edges cross'."""
    doc = valid_doc()
    doc["obstacles"] = [{"type": "polygon", "vertices": [[4.0, 4.0], [6.0, 4.0], [5.0, 6.0], [4.0, 4.0]]}]
    assert problems_of(doc) == ["obstacles[0].vertices[3]: repeats vertices[0] [4.0, 4.0]; give each vertex once "
                                "(the ring closes by itself: leave the last one out)"]
    doc["obstacles"] = [{"type": "polygon", "vertices": [[4.0, 4.0], [6.0, 4.0], [6.0, 4.0], [5.0, 6.0]]}]
    assert problems_of(doc) == ["obstacles[0].vertices[2]: repeats vertices[1] [6.0, 4.0]; give each vertex once"]


def test_lengths_in_centimetres_are_hinted():
    doc = valid_doc()
    doc["clearance"] = 5  # 5 cm given as 5 (m): every start and goal fails, and the last problem says why
    got = problems_of(doc)
    assert any("radius + clearance" in p for p in got)
    assert got[-1].startswith("clearance: 5 m, which the starts and goals above fail by, is a metre or more")
    assert "centimetres given for metres?" in got[-1]
    doc = valid_doc()
    doc["robot"] = {"radius": 15, "wheel_base": 0.2}
    assert any(p.startswith("robot.radius: 15 m is more than 10 times the wheel_base 0.2 m") for p in problems_of(doc))
    doc = valid_doc()
    doc["clearance"] = 0.5  # below a metre: the placements that fail by it get no hint
    doc["robots"][0]["start"] = [5.0, 3.5]  # 1.5 m from the pillar's centre, 0.5 m from its edge
    got = problems_of(doc)
    assert any("radius + clearance" in p for p in got) and not [p for p in got if p.startswith("clearance:")], got


def test_an_actuator_lag_in_milliseconds_is_refused_with_a_hint():
    doc = valid_doc()
    doc["disturbances"] = {"actuator_time_constant_s": 100}
    got = problems_of(doc)
    assert got == ["disturbances.actuator_time_constant_s: 100 s is more than 5 s, not a wheel actuator's lag (it is "
                   "in seconds, usually 0.02 to 0.3: milliseconds given?)"], got
    doc["disturbances"] = {"actuator_time_constant_s": 0.2}
    assert parse_scenario(doc).disturbances.actuator_time_constant_s == 0.2


def test_a_robot_written_in_centimetres_is_hinted():
    # the whole robot in cm (its ratios are a robot's): each size and the speed named, each with the unit hint
    doc = valid_doc()
    doc["robot"] = {"radius": 15, "wheel_radius": 7.5, "wheel_base": 20, "max_wheel_speed": 100}
    got = problems_of(doc)
    for key in ("radius", "wheel_radius", "wheel_base"):
        assert any(p.startswith(f"robot.{key}: ") and "centimetres given for metres?" in p for p in got), got
    assert any(p.startswith("robot.max_wheel_speed: 100 m/s is more than 20 m/s") and "cm/s given" in p
               for p in got), got
    # and nothing else: the starts and goals are not measured against a robot of 15 m (each failed by its size)
    assert all(p.startswith("robot.") for p in got), got
    doc = valid_doc()
    doc["robot"] = {"radius": 1.2, "wheel_radius": 0.3, "wheel_base": 1.8, "max_wheel_speed": 3.0}  # a big robot
    assert not any(p.startswith("robot.") for p in problems_of(doc))


def test_a_bad_robot_name_given_twice_is_reported_as_both():
    doc = valid_doc()
    for r in doc["robots"]:
        r["name"] = "robot-1"
    got = problems_of(doc)
    assert sum("must be a ROS name" in p for p in got) == 2, got
    assert any(p.startswith("robots[1].name: duplicate robot name 'robot-1'") for p in got), got


# --------------------------------------------------------------------------- bad input found by fuzzing (F1, F2, F9, F10)
SCENARIO_TEXT = """\
name: t
workspace: {xmin: 0.0, ymin: 0.0, xmax: 5.0, ymax: 4.0}
sample_time: 0.1
nominal_speed: 0.15
robots:
  - {name: robot1, start: [0.5, 0.5], goal: [4.5, 3.5]}
"""


def bringup_refusal(path: Path, capsys) -> str:
    """The one-line-per-problem refusal of ``bringup`` (exit 2, before any ROS) of the scenario ``path``."""
    from mrnav_sim.launch.bringup import main as bringup_main

    assert bringup_main([str(path), "--domain-id", "7", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"bringup: invalid scenario {path}:"), err
    return err


def test_a_robot_name_longer_than_64_characters_is_refused(tmp_path, capsys):
    doc = valid_doc()
    doc["robots"][0]["name"] = "r" * 64
    assert parse_scenario(doc).robots[0].name == "r" * 64
    doc["robots"][0]["name"] = "r" * 65
    got = problems_of(doc)
    assert got == ["robots[0].name: 65 characters (rrrrrrrrrrrrrrrrrrrr...), more than 64: the name prefixes every "
                   "topic, action and node name of the robot, and the longest, /<name>/navigate_to_pose/_action/"
                   "feedback, must stay within ROS's name limit (247 characters)"], got
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO_TEXT.replace("name: robot1", "name: " + "r" * 250))
    assert "robots[0].name: 250 characters" in bringup_refusal(path, capsys)


def test_a_reference_of_more_than_a_million_samples_is_refused(tmp_path, capsys):
    doc = valid_doc()
    doc["sample_time"] = 1e-9
    got = problems_of(doc)
    assert len(got) == 2 and got[0] == (
        "robot a: the straight line from start to goal, 11.314 m at nominal_speed 0.15 m/s with sample_time T = "
        "1e-09 s, already needs 7.54e+10 reference samples, more than 1,000,000 (T is in seconds, usually 0.01 to "
        "0.2, and speeds in m/s: raise T or the speed)"), got
    doc = valid_doc()
    doc["robots"][1]["nominal_speed"] = 1e-6  # the robot's own speed counts
    got = problems_of(doc)
    assert len(got) == 1 and got[0].startswith("robot b: the straight line from start to goal, 11.314 m at its "
                                               "nominal_speed 1e-06 m/s with sample_time T = 0.1 s, already needs "
                                               "1.13e+08 reference samples"), got
    doc = valid_doc()
    doc["sample_time"] = 0.001  # 75 000 samples: a fine T, not refused here
    parse_scenario(doc)
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO_TEXT.replace("sample_time: 0.1", "sample_time: 1.0e-9"))
    assert "robot robot1: the straight line from start to goal, 5.000 m" in bringup_refusal(path, capsys)


def test_the_repositorys_scenarios_are_far_from_the_sample_limit():
    from mrnav_sim.model.scenario import MAX_REFERENCE_SAMPLES

    for path in sorted((REPO / "config").glob("*.yaml")):
        text = path.read_text()
        if "robots:" not in text or "tasks" in path.name:
            continue
        sc = load_scenario(path)
        worst = max(abs(complex(*r.start) - complex(*r.goal)) / ((r.nominal_speed or sc.nominal_speed) * sc.sample_time)
                    for r in sc.robots)
        assert worst < MAX_REFERENCE_SAMPLES / 100, (path, worst)


def test_a_key_given_twice_is_refused_with_both_lines(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO_TEXT.replace("start: [0.5, 0.5],", "start: [0.5, 0.5], start: [4.5, 0.5],"))
    assert file_problems(path) == ["malformed YAML: robots[0]: key 'start' given twice (line 6, columns 20 and 39)"]
    path.write_text(SCENARIO_TEXT + "sample_time: 0.2\n")
    assert file_problems(path) == ["malformed YAML: key 'sample_time' given twice (lines 3 and 7)"]
    assert "key 'sample_time' given twice (lines 3 and 7)" in bringup_refusal(path, capsys)


def test_numbers_are_read_the_yaml_1_2_way(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO_TEXT.replace("xmax: 5.0", "xmax: 5e0").replace("ymax: 4.0", "ymax: 04")
                    .replace("sample_time: 0.1", "sample_time: 5e-2"))
    sc = load_scenario(path)
    assert sc.workspace.bounds == (0.0, 0.0, 5.0, 4.0) and sc.sample_time == 0.05
    path.write_text(SCENARIO_TEXT.replace("xmax: 5.0", "xmax: 010"))
    assert load_scenario(path).workspace.xmax == 10.0  # not octal 8
    path.write_text(SCENARIO_TEXT.replace("xmax: 5.0", "xmax: 5:00"))
    assert file_problems(path) == ["workspace.xmax: must be a finite number, got '5:00'"]  # not base-60 300
    path.write_text(SCENARIO_TEXT.replace("sample_time: 0.1", "sample_time: '1e-6'"))
    assert file_problems(path) == ["sample_time: '1e-6' is read as text, not a number: write it as 1.0e-6, unquoted"]
    path.write_text(SCENARIO_TEXT.replace("[4.5, 3.5]", "[4.5, '3.5']"))
    assert file_problems(path) == ["robots[0] (robot1).goal: must be a list [x, y] or [x, y, yaw] of finite numbers, "
                                   "got [4.5, '3.5'] ([1] '3.5' is read as text, not a number: write it as 3.5, "
                                   "unquoted)"]


@pytest.mark.parametrize("opening, closing", [("[", "]"), ("{a: ", "}")])
def test_yaml_nested_thousands_deep_is_refused_in_words(tmp_path, capsys, opening, closing):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO_TEXT.replace("robots:\n", "obstacles: " + opening * 5000 + closing * 5000 + "\nrobots:\n"))
    got = file_problems(path)
    assert len(got) == 1 and got[0].startswith("malformed YAML at line 5, column ") \
        and got[0].endswith(": nested too deeply (more than 100 levels of mappings and lists)"), got
    assert "nested too deeply" in bringup_refusal(path, capsys)
