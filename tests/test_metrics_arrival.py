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
