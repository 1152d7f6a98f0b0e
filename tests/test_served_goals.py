"""bringup --serve scores each robot against where its last plan ends (``task_list.served_goals``). No ROS."""
from __future__ import annotations

import math

from mrnav_sim.launch.task_list import served_goals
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
