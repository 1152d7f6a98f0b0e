"""The contact detector of ``mrnav_sim.launch.metrics`` on hand-made trajectories (no ROS).

Every expected value is derived by hand in a comment: footprint radius r, contact when two centres are
closer than 2 r or a centre is closer than r to an obstacle or wall; between two samples a robot moves
on the straight chord.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.launch.metrics import closest_approach, contacts, mission_metrics, obstacle_gaps
from mrnav_sim.model.geometry import Circle
from mrnav_sim.launch.run_log import RobotLog
from mrnav_sim.model.scenario import parse_scenario

T = 0.1


def _scenario(radius=0.25, obstacles=(), robots=2):
    doc = {"name": "contacts", "workspace": {"xmin": -5.0, "ymin": -5.0, "xmax": 5.0, "ymax": 5.0},
           "sample_time": T, "clearance": 0.0,
           "robot": {"radius": radius, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0},
           "obstacles": list(obstacles),
           "robots": [{"name": f"r{i}", "start": [-4.0 + 2.0 * i, -4.0], "goal": [-4.0 + 2.0 * i, 4.0]}
                      for i in range(robots)]}
    return parse_scenario(doc)


def _log(name, xy, first_step=0):
    xy = np.asarray(xy, dtype=float)
    t = (first_step + np.arange(len(xy))) * T
    pose = np.column_stack([xy, np.zeros(len(xy))])
    nan3 = np.full((len(xy), 3), np.nan)
    return RobotLog(name=name, t=t, pose=pose, cmd=np.zeros((len(xy), 2)), ref=nan3, err_robot=nan3.copy(),
                    err_map=nan3.copy())


def _line(x0, x1, y, n):
    return np.column_stack([np.linspace(x0, x1, n), np.full(n, y)])


def test_head_on_robots_make_one_robot_robot_episode_with_its_depth():
    # r = 0.25: contact below 0.5 m. A drives +x from -2 to 0 in 21 samples (0.1 m per step); B stands at 0.35.
    # Separation 0.35 - x: 0.55 at sample 18, 0.45 at sample 19, so the chord 18 -> 19 (t = 1.8 s) is the first
    # to enter; deepest 0.35 at x = 0: depth 0.15.
    sc = _scenario()
    a = _log("r0", _line(-2.0, 0.0, 0.0, 21))
    b = _log("r1", np.tile([0.35, 0.0], (21, 1)))
    events, min_sep, _ = contacts(sc, [a, b])
    rr = [e for e in events if e["kind"] == "robot-robot"]
    assert len(rr) == 1
    assert rr[0]["robots"] == ["r0", "r1"]
    assert rr[0]["t_s"] == pytest.approx(1.8)
    assert rr[0]["depth_m"] == pytest.approx(0.15)
    assert min_sep == pytest.approx(0.35)


def test_touching_is_not_a_contact_and_a_millimetre_closer_is():
    # Centres exactly 2 r = 0.5 m apart (exact in binary): gap 0, no contact; 0.499 m: contact 1 mm deep.
    sc = _scenario()
    a = _log("r0", np.tile([1.0, 0.0], (5, 1)))
    events, min_sep, _ = contacts(sc, [a, _log("r1", np.tile([1.5, 0.0], (5, 1)))])
    assert [e for e in events if e["kind"] == "robot-robot"] == [] and min_sep == 0.5
    events, _, _ = contacts(sc, [a, _log("r1", np.tile([1.499, 0.0], (5, 1)))])
    rr = [e for e in events if e["kind"] == "robot-robot"]
    assert len(rr) == 1 and rr[0]["depth_m"] == pytest.approx(0.001) and rr[0]["t_s"] == 0.0


def test_robots_grazing_between_samples_are_caught():
    # r = 0.15: contact below 0.3 m. B stands at the origin; A passes at y = 0.25 from x = -0.3 to 0.3 in one
    # step. Both samples are hypot(0.3, 0.25) = 0.39 m away (clear); mid-chord A is 0.25 m away: 5 cm deep.
    sc = _scenario(radius=0.15)
    a = _log("r0", [[-0.3, 0.25], [0.3, 0.25]])
    b = _log("r1", [[0.0, 0.0], [0.0, 0.0]])
    assert np.min(np.hypot(*(a.pose[:, :2] - b.pose[:, :2]).T)) > 0.3  # a sample-only detector sees nothing
    events, min_sep, _ = contacts(sc, [a, b])
    assert min_sep == pytest.approx(0.25)
    assert [(e["kind"], round(e["depth_m"], 9), e["t_s"]) for e in events] == [("robot-robot", 0.05, 0.0)]


def test_two_robots_moving_past_each_other_between_samples():
    # Both move: A from (-0.2, 0) to (0.2, 0), B from (0.2, 0.1) to (-0.2, 0.1). Difference d = A - B goes from
    # (-0.4, -0.1) to (0.4, -0.1): closest approach 0.1 m at mid-step; r = 0.15 gives a 0.2 m deep contact.
    np.testing.assert_allclose(closest_approach(np.array([[-0.2, 0.0], [0.2, 0.0]]),
                                                np.array([[0.2, 0.1], [-0.2, 0.1]])), [0.1, math.hypot(0.4, 0.1)])


def test_robot_driving_into_an_obstacle_and_out_again():
    # Circle radius 0.5 at (3, 0); r = 0.25: contact when the centre is closer than 0.75 m, i.e. x in (2.25,
    # 3.75). A drives from x = 1.0 to 4.5 along y = 0, 0.1 m per step: chords 2.2 -> 2.3 (step 12, t = 1.2 s)
    # to 3.7 -> 3.8 enter it; the centre crosses the obstacle: depth 0.5 + 0.25 = 0.75 (signed -0.5 at x = 3).
    sc = _scenario(obstacles=[{"type": "circle", "center": [3.0, 0.0], "radius": 0.5}], robots=1)
    events, _, min_clear = contacts(sc, [_log("r0", _line(1.0, 4.5, 0.0, 36))])
    assert len(events) == 1
    ev = events[0]
    assert ev["kind"] == "robot-obstacle" and ev["robots"] == ["r0"]
    assert ev["t_s"] == pytest.approx(1.2)
    assert ev["depth_m"] == pytest.approx(0.75)
    assert min_clear == pytest.approx(-0.75)


def test_robot_grazing_an_obstacle_between_samples_is_caught():
    # Circle radius 0.3 at the origin, r = 0.15: contact when the chord comes closer than 0.45 m to the centre.
    # Chord from (-0.4, 0.4) to (0.4, 0.4): its ends are 0.566 m away (clear), its middle 0.4 m: 5 cm deep.
    circle = Circle(center=(0.0, 0.0), radius=0.3)
    xy = np.array([[-0.4, 0.4], [0.4, 0.4]])
    assert np.all(circle.signed_distance(xy) - 0.15 > 0)  # a sample-only detector sees nothing
    np.testing.assert_allclose(obstacle_gaps([circle], xy, 0.15), [-0.05, math.hypot(0.4, 0.4) - 0.45])
    sc = _scenario(radius=0.15, obstacles=[{"type": "circle", "center": [0.0, 0.0], "radius": 0.3}], robots=1)
    events, _, min_clear = contacts(sc, [_log("r0", xy)])
    assert [(e["kind"], round(e["depth_m"], 9)) for e in events] == [("robot-obstacle", 0.05)]
    assert min_clear == pytest.approx(-0.05)


def test_rectangle_and_polygon_contacts_and_two_separate_episodes():
    # Rectangle [1, 2] x [-1, 1]; r = 0.25. A moves along y = 0 from x = 0 to 3 and back: it is inside the
    # rectangle's reach (x in (0.75, 2.25)) on the way there and on the way back: two episodes, each 0.75 deep
    # (0.5 m inside at x = 1.5, plus r).
    sc = _scenario(obstacles=[{"type": "rectangle", "min": [1.0, -1.0], "max": [2.0, 1.0]},
                              {"type": "polygon", "vertices": [[-3.0, 3.0], [-2.0, 3.0], [-2.5, 4.0]]}], robots=1)
    there = _line(0.0, 3.0, 0.0, 31)
    path = np.vstack([there, there[::-1][1:]])
    events, _, _ = contacts(sc, [_log("r0", path)])
    assert [e["kind"] for e in events] == ["robot-obstacle", "robot-obstacle"]
    assert all(e["depth_m"] == pytest.approx(0.75) for e in events)
    assert events[1]["t_s"] > 3.0
    # The triangle: approaching its base y = 3 from below to y = 2.9 (centre 0.1 m from it): 0.15 m deep.
    events, _, min_clear = contacts(sc, [_log("r0", [[-2.5, 2.0], [-2.5, 2.5], [-2.5, 2.9]])])
    assert [e["kind"] for e in events] == ["robot-obstacle"]
    assert events[0]["depth_m"] == pytest.approx(0.15) and events[0]["t_s"] == pytest.approx(0.1)


def test_robot_at_a_wall():
    # Workspace x >= -5; r = 0.25. A stops with its centre at x = -4.9: 0.1 m from the wall, 0.15 m deep.
    # At x = -4.75 it touches (gap 0): not a contact.
    sc = _scenario(robots=1)
    events, _, min_clear = contacts(sc, [_log("r0", _line(-4.0, -4.75, 0.0, 4))])
    assert events == [] and min_clear == pytest.approx(0.0, abs=1e-12)
    events, _, min_clear = contacts(sc, [_log("r0", [[-4.0, 0.0], [-4.5, 0.0], [-4.9, 0.0], [-4.5, 0.0]])])
    assert [(e["kind"], e["t_s"]) for e in events] == [("robot-wall", pytest.approx(0.2))]
    assert events[0]["depth_m"] == pytest.approx(0.15) and min_clear == pytest.approx(-0.15)


def test_a_clear_run_reports_nothing_and_the_document_carries_the_events():
    # Two robots 2 m apart driving in parallel, far from everything: no event; the separation is exact.
    sc = _scenario(radius=0.15)
    a, b = _log("r0", _line(-1.0, 1.0, 0.0, 21)), _log("r1", _line(-1.0, 1.0, 2.0, 21))
    events, min_sep, min_clear = contacts(sc, [a, b])
    assert events == [] and min_sep == pytest.approx(2.0) and min_clear == pytest.approx(3.0 - 0.15)
    # A contact lands in the metrics document's "collisions" with the robot names.
    crash = _log("r1", _line(1.0, -1.0, 0.0, 21))
    doc = mission_metrics(sc, [a, crash], {"r0": True, "r1": True}, {}, {}, 2.0, 1.0)
    assert [e["kind"] for e in doc["collisions"]] == ["robot-robot"]
    assert doc["collisions"][0]["robots"] == ["r0", "r1"] and doc["min_robot_separation_m"] == pytest.approx(0.0)


def test_robots_logged_over_different_steps_are_compared_on_common_steps_only():
    # B's log starts 5 steps later; A at step k is at x = 0.1 k, B stands at x = 1.05 (its samples from step 5).
    # Common steps 5..10: closest 0.05 m at step 10; before step 5 nothing is compared.
    sc = _scenario(radius=0.15)
    a = _log("r0", _line(0.0, 1.0, 0.0, 11))
    b = _log("r1", np.tile([1.05, 0.0], (6, 1)), first_step=5)
    events, min_sep, _ = contacts(sc, [a, b])
    assert min_sep == pytest.approx(0.05)
    # separation 1.05 - 0.1 k: 0.35 at step 7, 0.25 at step 8: the chord 7 -> 8 is the first below 0.3 m
    assert [(e["kind"], e["t_s"]) for e in events] == [("robot-robot", pytest.approx(0.7))]


def test_a_task_runs_robots_have_no_plan_figures_even_back_at_their_start():
    """A task list's plans are the robots parked at their starts (length 0, a millisecond): a robot whose last task
    brings it back to its start has a measured goal where that plan ends, yet those are not its tasks' figures
    (the summary showed 0.00 m and 1 ms after 20 m of driving)."""
    from dataclasses import replace

    sc = _scenario(robots=1)
    back = replace(sc, robots=(replace(sc.robots[0], goal=sc.robots[0].start),))  # there and back
    parked = {"robots": [{"name": "r0", "length_m": 0.0, "planning_time_s": 0.001,
                          "waypoints": [list(sc.robots[0].start), list(sc.robots[0].start)]}]}
    log = _log("r0", [list(sc.robots[0].start)] * 3)
    doc = mission_metrics(back, [log], {"r0": True}, parked, {}, 0.3, 0.1, task_run=True)
    assert doc["robots"][0]["path_length_m"] is None and doc["robots"][0]["planning_time_s"] is None
    # a scenario run whose plan ends at the measured goal keeps them (the rule that drops them is the task run)
    doc = mission_metrics(back, [log], {"r0": True}, parked, {}, 0.3, 0.1)
    assert doc["robots"][0]["path_length_m"] == 0.0 and doc["robots"][0]["planning_time_s"] == 0.001
