"""The launcher's progress line: every robot of a small fleet, a summary of a large one (pure)."""
from __future__ import annotations

import math

from mrnav_sim.launch.progress_line import FARTHEST, PER_ROBOT_UP_TO, RobotProgress, progress_line, progress_now


def test_a_small_fleet_lists_every_robot_as_before():
    robots = [RobotProgress("robot1", 0.45, 2.1, "tracking"), RobotProgress("robot2", None, math.nan, "no status")]
    line = progress_line(3.6, 7.12, robots)
    assert line == "t =    3.6 s  x  7.1 real time | robot1  45%  2.10 m (tracking) | robot2   -   nan m (no status)"


def test_a_large_fleet_gets_one_summary_naming_the_robots_farthest_from_their_goals():
    n = PER_ROBOT_UP_TO + 92
    robots = [RobotProgress(f"r{i:03d}", i / (n - 1), 0.01 * i, "goal reached" if i < 10 else "tracking")
              for i in range(n)]
    robots[40] = RobotProgress("r040", 0.02, 9.5, "holding")  # the laggard
    robots[41] = RobotProgress("r041", None, math.nan, "no status")
    line = progress_line(12.0, 10.0, robots)
    assert "r050" not in line and len(line) < 300  # not every robot
    assert f"{n} robots: 88 tracking, 10 goal reached, 1 holding, 1 no status" in line
    assert "progress 0% least, 51% median" in line  # r041 (no status) not counted
    farthest = line.split("farthest from goal: ")[1].split(", ")
    assert len(farthest) == FARTHEST
    assert farthest[0] == "r040 9.50 m (holding)" and farthest[1].startswith(f"r{n - 1:03d} ")
    # every robot arrived: no "farthest" robots (one at 0.00 m said nothing)
    arrived = [RobotProgress(f"r{i:03d}", 1.0, 0.001 * i, "goal reached") for i in range(n)]
    line = progress_line(40.0, 10.0, arrived)
    assert f"{n} robots: {n} goal reached" in line and "farthest" not in line, line


def test_progress_runs_on_with_simulated_time_while_tracking_and_only_then():
    # a status at t = 10 s said 20 % of a 40 s reference: at t = 18 s the robot is 8 s further, 40 %
    assert math.isclose(progress_now(0.2, True, 10.0, 18.0, 40.0), 0.4)
    assert progress_now(0.9, True, 10.0, 30.0, 40.0) == 1.0  # never past the end
    assert progress_now(0.2, True, 10.0, 9.0, 40.0) == 0.2  # a status newer than the time reached: as it says
    for args in ((0.2, False, 10.0, 18.0, 40.0), (0.0, True, 10.0, 18.0, 0.0), (0.3, True, math.nan, 18.0, 40.0)):
        assert progress_now(*args) == args[0]  # holding, homing, reached; no reference span; no stamp


def test_progress_is_shown_along_the_path_not_the_references_time():
    import numpy as np

    from mrnav_sim.launch.progress_line import path_fraction

    # a goal served at run time: the new reference takes the parked robot's over from 75.4 s, rests till 286 s,
    # then drives 5 m in 40 s; at 296 s (time fraction 0.87) it has driven a quarter of the way, not 87 %
    t = np.array([75.4, 286.0, 326.0])
    s = np.array([0.0, 0.0, 5.0])
    assert math.isclose(path_fraction((296.0 - 75.4) / (326.0 - 75.4), t, s), 0.25)
    assert path_fraction(0.5, t, s) == 0.0 and path_fraction(1.0, t, s) == 1.0
    assert path_fraction(0.4, np.array([0.0, 5.0]), np.zeros(2)) == 0.4  # a turn in place only: its time fraction
    assert path_fraction(0.4, np.array([3.0]), np.zeros(1)) == 0.4


def test_a_robot_that_reached_a_goal_with_its_next_plan_out_says_so():
    from mrnav_sim.launch.progress_line import shown_state

    # reached at t = 30.2 s; the next task's plan came at 31.5 s: not "goal reached" 2 m from its next goal
    assert shown_state("goal reached", 30.2, 31.5) == "next plan since t = 31.5 s"
    assert shown_state("goal reached", 30.2, 0.0) == "goal reached"  # the plan it reached
    assert shown_state("goal reached", 30.2, None) == "goal reached"
    assert shown_state("goal reached", math.nan, 31.5) == "goal reached"
    assert shown_state("tracking", 30.2, 31.5) == "tracking"  # (a re-plan while it drives: its state as it says)
    # held where a canceled or aborted served goal stopped it: not counted among the robots at a goal
    assert shown_state("goal reached", 30.2, 0.0, "canceled") == "holding (canceled)"
    assert shown_state("goal reached", 30.2, 0.0, "aborted") == "holding (aborted)"
    for ended in ("succeeded", "superseded", "rejected", None):
        assert shown_state("goal reached", 30.2, 0.0, ended) == "goal reached"
    assert shown_state("tracking", 30.2, 0.0, "canceled") == "tracking"  # (still stopping)


def test_a_paused_run_says_so_first_and_how_to_resume():
    robots = [RobotProgress("robot1", 0.12, 4.0, "tracking")]
    line = progress_line(5.0, 1.2, robots, paused=True)
    assert line.startswith("t =    5.0 s  x  1.2 real time | PAUSED (service call /mrnav/sim/start resumes) | robot1")
    assert "PAUSED" not in progress_line(5.0, 1.2, robots)
    # a pause of a moment (a live re-plan pauses and resumes by itself) does not tell the user to resume it
    brief = progress_line(5.0, 1.2, robots, paused=True, paused_for=0.3)
    assert "PAUSED" not in brief and "real time | paused | robot1" in brief
    assert "PAUSED (service call" in progress_line(5.0, 1.2, robots, paused=True, paused_for=2.5)
