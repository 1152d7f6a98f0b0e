"""Arrival time, makespan and sum of costs of metrics.json, on hand-made logs (no ROS)."""
from __future__ import annotations

import numpy as np

from mrnav_sim.launch.metrics import arrival_time
from mrnav_sim.launch.run_log import RobotLog


def _log(xs):
    """A robot moving along x with positions ``xs`` sampled every 0.1 s."""
    xs = np.asarray(xs, dtype=float)
    poses = {k: (x, 0.0, 0.0) for k, x in enumerate(xs)}
    return RobotLog.from_steps("r", 0.1, poses, {}, None)


def test_arrival_is_the_first_time_it_stays_at_the_goal():
    # reaches x = 1 at step 3, leaves it (overshoot of 5 cm) at step 4, back and staying from step 6
    log = _log([0.0, 0.5, 0.9, 1.0, 1.05, 1.03, 1.01, 1.0, 1.0])
    assert abs(arrival_time(log, (1.0, 0.0)) - 0.6) < 1e-9


def test_never_arrived_or_already_there():
    assert arrival_time(_log([0.0, 0.2, 0.4]), (1.0, 0.0)) is None
    assert arrival_time(_log([1.0, 1.0, 1.0]), (1.0, 0.0)) == 0.0


def _turning_log(yaws, x=1.0):
    """A robot standing at (x, 0) whose heading goes through ``yaws`` [rad], sampled every 0.1 s."""
    poses = {k: (x, 0.0, yaw) for k, yaw in enumerate(yaws)}
    return RobotLog.from_steps("r", 0.1, poses, {}, None)


def test_with_a_goal_yaw_the_arrival_waits_for_the_final_turn():
    # at the goal from the start, turning a quarter turn until step 5; a goal without yaw was reached at once
    yaws = [0.0, 0.3, 0.8, 1.2, 1.5, 1.5700, 1.5705, 1.5705]
    log = _turning_log(yaws)
    assert arrival_time(log, (1.0, 0.0)) == 0.0
    assert abs(arrival_time(log, (1.0, 0.0), goal_yaw=1.5708) - 0.5) < 1e-9
    # the heading where it comes to rest counts, not the goal yaw: a robot left 0.1 rad off has still arrived
    assert abs(arrival_time(_turning_log([0.0, 0.7, 1.4, 1.47, 1.47]), (1.0, 0.0), goal_yaw=1.5708) - 0.3) < 1e-9
    # across the +-pi seam: 3.11 and -3.135 rad are 0.038 rad apart, more than the 0.02 rad tolerance
    assert abs(arrival_time(_turning_log([2.9, 3.11, -3.135, -3.135]), (1.0, 0.0), goal_yaw=-3.14) - 0.2) < 1e-9
    assert abs(arrival_time(_turning_log([2.9, 3.14, -3.14, -3.14]), (1.0, 0.0), goal_yaw=-3.14) - 0.1) < 1e-9
