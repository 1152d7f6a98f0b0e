"""The goals a run's per-robot metrics are measured against: with --serve where each robot's last plan ends
(``task_list.served_goals``), with --tasks each robot's last task (``task_list.final_goals``). No ROS."""
from __future__ import annotations

import math

from dataclasses import replace

from mrnav_sim.launch.task_list import final_goals, parse_tasks, served_goals
from mrnav_sim.model.scenario import load_scenario
from test_graph import PAPER


def test_a_robot_sent_elsewhere_is_scored_against_its_plan_end_the_others_keep_their_goals():
    scn = load_scenario(PAPER)
    r1, r2, r3 = scn.robot_names
    g2 = scn.task(r2).goal
    ends = {r1: (3.0, 2.0), r2: (g2[0] + 4e-4, g2[1]), r3: None}  # r2's plan ends at its goal (float noise)
    scored = served_goals(scn, ends)
    assert scored.task(r1).goal == (3.0, 2.0) and scored.task(r1).goal_yaw is None
    assert scored.task(r1).start == scn.task(r1).start
    assert scored.task(r2) == scn.task(r2) and scored.task(r3) == scn.task(r3)
    assert scored.robot_names == scn.robot_names and scored.obstacles == scn.obstacles
    assert math.dist(scored.task(r1).goal, scn.task(r1).goal) > 1.0  # it did move: the test is not vacuous


def test_a_robot_served_a_goal_with_a_heading_is_scored_against_its_plans_final_turn():
    """A plan that ends in a turn in place went to a goal with a yaw: the launcher scores the robot against that
    heading (``final_turn_heading`` of its plan); a plan that ends at its arrival heading gives no yaw."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from mrnav_sim.ros.ros_conversions import final_turn_heading, yaw_quaternion

    def path(*poses):
        msg = Path()
        for x, y, yaw in poses:
            p = PoseStamped()
            p.pose.position.x, p.pose.position.y = x, y
            p.pose.orientation = yaw_quaternion(yaw)
            msg.poses.append(p)
        return msg

    turned = path((1.0, 1.0, 0.0), (2.0, 1.0, 0.0), (2.0, 1.0, 0.4), (2.0, 1.0, 0.8))
    assert abs(final_turn_heading(turned) - 0.8) < 1e-12
    assert final_turn_heading(path((1.0, 1.0, 0.0), (2.0, 1.0, 0.0))) is None  # ends where it arrives, as it arrives
    assert final_turn_heading(path((1.0, 1.0, 0.0), (2.0, 1.0, 0.3))) is None  # heading changes while it moves
    assert final_turn_heading(path((2.0, 1.0, 0.0), (2.0, 1.0, 0.0))) is None  # a wait, no turn
    assert final_turn_heading(path((2.0, 1.0, 0.5))) is None and final_turn_heading(Path()) is None
    scn = load_scenario(PAPER)
    r1, r2, r3 = scn.robot_names
    ends = {r1: (3.0, 2.0), r2: (4.5, 4.5), r3: None}
    scored = served_goals(scn, ends, headings={r1: 0.8, r2: None, r3: 1.0})
    assert scored.task(r1).goal == (3.0, 2.0) and scored.task(r1).goal_yaw == 0.8
    assert scored.task(r2).goal == (4.5, 4.5) and scored.task(r2).goal_yaw is None
    assert scored.task(r3) == scn.task(r3)  # no plan: its scenario goal and yaw, whatever the heading says


def test_a_task_list_run_is_scored_against_each_robots_last_task_goal_and_yaw():
    scn = load_scenario(PAPER)
    r1, r2, r3 = scn.robot_names
    scn = replace(scn, robots=tuple(replace(r, goal_yaw=0.5) for r in scn.robots))  # scenario yaws the tasks replace
    tasks = parse_tasks([{"robot": r1, "goal": [3.0, 2.0]}, {"robot": r2, "goal": [1.0, 6.3]},
                         {"robot": r1, "goal": [6.0, 1.0, 1.57]}], scn)
    scored = final_goals(scn, tasks)
    assert scored.task(r1).goal == (6.0, 1.0) and scored.task(r1).goal_yaw == 1.57  # its last task, with its yaw
    assert scored.task(r2).goal == (1.0, 6.3) and scored.task(r2).goal_yaw is None  # a last task without a yaw
    assert scored.task(r3).goal == scn.task(r3).start and scored.task(r3).goal_yaw is None  # no task: it holds
    assert [scored.task(n).start for n in scored.robot_names] == [scn.task(n).start for n in scn.robot_names]


def test_a_task_lists_problems_are_listed_one_per_line_as_a_scenarios():
    import pytest

    from mrnav_sim.launch.task_list import TaskListError, parse_tasks

    scn = load_scenario(PAPER)
    with pytest.raises(TaskListError) as info:
        parse_tasks([{"robot": "robot9", "goal": [3, 2]}, {"robot": "robot1", "goal": [3.0]}], scn, "t.yaml")
    lines = str(info.value).splitlines()
    assert lines[0] == "task list t.yaml:" and lines[1].startswith("  - task 0: robot 'robot9'")
    assert lines[2].startswith("  - task 1: goal must be")
    with pytest.raises(TaskListError) as info:
        parse_tasks([{"robot": "robot9", "goal": [3, 2]}], scn, "t.yaml")
    assert str(info.value).startswith("task list t.yaml: task 0: robot 'robot9'")  # one: on the line


def test_a_task_with_a_key_that_is_no_word_is_refused_naming_it_not_a_type_error():
    """YAML reads ``1: 2`` and ``null: 3`` as keys 1 and None: beside a word key they were sorted as they came, and
    the launcher printed a TypeError's traceback ('<' not supported between 'int' and 'str') instead of exit 2."""
    import pytest

    from mrnav_sim.launch.task_list import TaskListError

    scn = load_scenario(PAPER)
    with pytest.raises(TaskListError) as info:
        parse_tasks([{"robot": "robot1", "goal": [3.0, 2.0], 1: 2, None: 3, "x": 4}], scn, "t.yaml")
    assert str(info.value) == "task list t.yaml: task 0: unknown key(s) 1, None, x (known: robot, goal, at)"


def test_a_task_with_a_yaw_arrives_after_its_final_turn():
    """As a robot's ``arrival_time_s``: a task with a yaw has arrived once the robot also rests at its heading (the
    task table said 54.2 s where robot3's arrival, after its turn, was 56.2 s)."""
    from mrnav_sim.launch.task_list import Schedule, Task, task_metrics

    dt = 0.1
    tasks = [Task(0, "r1", (1.0, 0.0), 1.57, 0.0), Task(1, "r2", (1.0, 0.0), None, 0.0)]
    schedule = Schedule(tasks)
    for task in tasks:
        schedule.start(task, 0.0)
        schedule.end(task, True, "reached", "", 3.0)
    # both drive to (1, 0) in 10 steps, then turn in place from 0 to 1.57 rad over the next 10
    track = {k: (min(k, 10) / 10, 0.0, 0.157 * min(max(k - 10, 0), 10)) for k in range(31)}
    got = task_metrics(schedule, {"r1": track, "r2": track}, dt, 3.0)
    assert got[0]["arrival_s"] == 2.0 and got[1]["arrival_s"] == 1.0
    assert got[0]["final_position_error_m"] == 0.0


def test_a_task_whose_at_is_after_the_run_says_so():
    """A task never started because its ``at`` lies beyond the run's end says that as its reason (the failure said
    only "not started"); one not started behind its robot's earlier task has no reason to give."""
    from mrnav_sim.launch.task_list import Schedule, Task, task_metrics

    tasks = [Task(0, "r1", (1.0, 0.0), None, 0.0), Task(1, "r1", (2.0, 0.0), None, 1e9), Task(2, "r2", (1.0, 0.0), None, 0.0)]
    schedule = Schedule(tasks)
    schedule.start(tasks[0], 0.0)
    got = task_metrics(schedule, {}, 0.1, 25.0)
    assert [(t["result"], t["reason"]) for t in got] == [
        ("unfinished", ""), ("not started", "its at (1e+09 s) was after the run ended (25.0 s)"), ("not started", "")]


def test_a_task_list_with_thousands_of_problems_shows_the_first_twenty():
    """Every problem is kept (``problems``) and the message lists the first twenty, then how many more (a list of
    10 000 tasks with one bad goal in four printed 2500 lines)."""
    import pytest

    from mrnav_sim.launch.task_list import SHOWN_PROBLEMS, TaskListError

    scn = load_scenario(PAPER)
    doc = [{"robot": "robot1", "goal": [5.9, 1.1] if i % 4 else [30.0, 1.0]} for i in range(400)]
    with pytest.raises(TaskListError) as exc:
        parse_tasks(doc, scn)
    assert len(exc.value.problems) == 100 and SHOWN_PROBLEMS == 20
    lines = str(exc.value).splitlines()
    assert len(lines) == 1 + 20 + 1 and lines[-1] == "  - ... and 80 more problem(s)"
    assert lines[1].startswith("  - task 0: goal (30.000, 1.000) is outside the workspace")
