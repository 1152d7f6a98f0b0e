"""Driving through a rest without stopping (mrnav_planner.live.blend): the slow-down into the rest and the speed-up
out of it re-timed as one speed change along the same polyline, refused at a sharp corner or a turn in place."""
from __future__ import annotations

import math

import numpy as np

from mrnav_sim.model.kinematics import RobotParams
from mrnav_planner.live.blend import largest_wheel_step, through_rest

DT = 0.1
ROBOT = RobotParams()
LIMIT = 0.05  # [m/s] a wheel speed's change per step (0.5 m/s^2)


def _ramp(n: int, v: float) -> np.ndarray:
    """Arc lengths of a raised-cosine ramp from v to 0 over n steps [m]."""
    tau = np.arange(n + 1) * DT
    span = n * DT
    return v * (tau / 2.0 + span / (2.0 * math.pi) * np.sin(math.pi * tau / span))


def _track(turn: float, hold_turn: float = 0.0):
    """Cruise at 0.15 m/s along +x, a ramp down to rest at (3, 0), one sample held (turning ``hold_turn`` rad on the
    spot), then a ramp up and cruise on towards ``turn`` rad."""
    v, n = 0.15, 12
    down = _ramp(n, v)
    s_in = np.concatenate([np.arange(20) * v * DT, 20 * v * DT + down])
    length_in = s_in[-1]
    xy_in = np.column_stack([s_in - length_in + 3.0, np.zeros_like(s_in)])
    up = down[-1] - down[::-1]
    s_out = np.concatenate([up, up[-1] + v * DT * np.arange(1, 21)])
    d = np.array([math.cos(turn), math.sin(turn)])
    xy_out = np.array([3.0, 0.0]) + s_out[:, None] * d
    xy = np.vstack([xy_in, xy_in[-1:], xy_out[1:]])
    yaw = np.concatenate([np.zeros(len(xy_in)), [hold_turn], np.full(len(xy_out) - 1, turn)])
    rest = len(xy_in) - 1
    return xy, yaw, rest


def test_a_rest_straight_on_is_driven_through_at_speed_on_the_same_line():
    xy, yaw, rest = _track(0.0)
    got = through_rest(xy, yaw, rest, 30, DT, ROBOT, LIMIT, lambda x, y: True)
    assert got is not None
    new_xy, new_yaw, a = got
    assert np.array_equal(new_xy[:a], xy[:a]) and np.allclose(new_xy[-1], xy[-1])
    assert len(new_xy) < len(xy) - 10  # the slow-down and speed-up took about 1.3 s more
    assert np.allclose(new_xy[:, 1], 0.0) and np.all(np.diff(new_xy[:, 0]) > 0.14 * DT)  # on the line, at speed
    assert largest_wheel_step(new_xy, new_yaw, DT, ROBOT) <= LIMIT


def test_a_bend_passes_with_no_larger_wheel_step_than_the_rest_and_a_turn_in_place_keeps_the_rest():
    xy, yaw, rest = _track(0.05)
    got = through_rest(xy, yaw, rest, 30, DT, ROBOT, LIMIT, lambda x, y: True)
    assert got is not None and largest_wheel_step(got[0], got[1], DT, ROBOT) <= 1.05 * LIMIT
    # 0.4 rad (under the planner's turn_threshold: no turn in place): the heading of one sample changes the wheels
    # by 0.2 m/s, at rest as at speed; driven through, never more than at rest
    xy, yaw, rest = _track(0.4)
    at_rest = largest_wheel_step(xy, yaw, DT, ROBOT)
    got = through_rest(xy, yaw, rest, 30, DT, ROBOT, LIMIT, lambda x, y: True)
    assert at_rest > 3 * LIMIT and got is not None and largest_wheel_step(got[0], got[1], DT, ROBOT) <= at_rest
    xy, yaw, rest = _track(0.0, hold_turn=0.2)  # a turn on the spot at the rest
    assert through_rest(xy, yaw, rest, 30, DT, ROBOT, LIMIT, lambda x, y: True) is None


def test_the_callers_check_decides_and_the_end_of_a_track_is_no_rest_to_pass():
    xy, yaw, rest = _track(0.0)
    seen = []
    assert through_rest(xy, yaw, rest, 30, DT, ROBOT, LIMIT, lambda x, y: seen.append(len(x)) or False) is None
    assert seen and seen[0] < len(xy)
    assert through_rest(xy, yaw, len(xy) - 1, 30, DT, ROBOT, LIMIT, lambda x, y: True) is None
