"""A run-time goal's orientation (the heading read from its quaternion, the quaternions refused) and a far goal's
message (pure, no graph)."""
from __future__ import annotations

import math

from mrnav_planner.live.goal_check import goal_yaw, orientation_problem


def test_a_quaternion_that_is_not_finite_is_refused_naming_it():
    """A NaN or infinite component gave a NaN heading that the planner drove as "no goal heading": the goal was
    reached with code REACHED, its orientation silently dropped."""
    for q in ((math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, math.inf, 1.0), (0.0, 0.0, 0.0, -math.inf)):
        why = orientation_problem(*q)
        assert why is not None and why.startswith("goal orientation (x, y, z, w) = (") and "is not finite" in why, q
    assert "(nan, 0, 0, 1)" in orientation_problem(math.nan, 0.0, 0.0, 1.0)
    for q in ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 2.0, 0.0), (0.0, 0.0, 1e300, 1e300)):
        assert orientation_problem(*q) is None, q


def test_the_heading_of_a_quaternion_of_any_finite_norm():
    """As tf2 reads it, the normalised quaternion's heading; huge and tiny components no longer overflow to NaN or
    underflow to 0."""
    assert goal_yaw(0.0, 0.0, 0.0, 0.0) is None  # no goal heading
    assert goal_yaw(0.0, 0.0, 0.0, 1.0) == 0.0
    assert math.isclose(goal_yaw(0.0, 0.0, 1.0, 1.0), math.pi / 2)
    assert math.isclose(goal_yaw(0.0, 0.0, 2.0, 0.0), math.pi)
    assert math.isclose(goal_yaw(0.0, 0.0, 1e200, 1e200), math.pi / 2)
    assert math.isclose(goal_yaw(0.0, 0.0, 1e300, 1e300), math.pi / 2)
    assert math.isclose(goal_yaw(0.0, 0.0, 1e-200, 1e-200), math.pi / 2)
    assert math.isclose(goal_yaw(0.0, 0.0, 5e-324, 5e-324), math.pi / 2)
    assert math.isnan(goal_yaw(math.nan, 0.0, 0.0, 1.0))


def test_a_goal_a_googol_of_metres_away_is_refused_in_a_short_message():
    """1e300 m was written with three decimals: a 304-digit number in the refusal (the planner's log and the result's
    reason) and in ``mrnav-goal``'s accepted line."""
    from mrnav_sim.model.goal_point import point_problem, point_text
    from mrnav_sim.model.scenario import load_scenario
    from test_graph import PAPER

    why = point_problem(load_scenario(PAPER), (1e300, 2.0))
    assert why == "goal (1e+300, 2.000) is outside the workspace [0.0, 0.0, 7.0, 7.0]", why
    assert point_text(-1e300, 1e300, decimals=2) == "(-1e+300, 1e+300)"
    assert point_text(3.0, 2.0) == "(3.000, 2.000)" and point_text(999999.0, -2.5, decimals=2) == "(999999.00, -2.50)"
