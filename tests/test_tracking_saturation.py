"""The offline tracking loop (``evaluation.tracking.simulate``) limits a command beyond the robot's wheel-speed limit
as the robot does, with or without wheel noise: the controller measures the limited speeds, and the run counts the
steps as saturated. Before, without noise, a controller that did not clamp its own commands was fed back the raw
command (2 m/s on a robot limited to 1 m/s) and the run counted no saturated step, while the pose moved at the limit
(``kinematics.step`` limits internally); with noise the same controller was fed back the limited speeds."""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_controller.evaluation.tracking import metrics, simulate
from mrnav_sim.model.kinematics import RobotParams


class Greedy:
    """A controller of one's own that asks for 2 m/s on both wheels and never says it clamped."""

    name = "greedy"

    def reset(self):
        self.seen = []

    def command(self, pose, ref_pose, ref_speeds, measured):
        self.seen.append(np.array(measured, dtype=float))
        return np.array([2.0, 2.0]), False


@pytest.mark.parametrize("noise", [0.0, 1e-9])
def test_a_command_beyond_the_limit_is_limited_fed_back_and_counted(noise):
    params = RobotParams()
    xy = np.column_stack([np.arange(0.0, 3.0, 0.05), np.zeros(60)])
    ctrl = Greedy()
    run = simulate(xy, 0.1, params, ctrl, wheel_noise=noise)
    m = metrics(run)
    limit = params.max_wheel_speed
    assert np.max(np.abs(run.applied)) <= limit + 1e-12
    assert max(float(np.max(np.abs(s))) for s in ctrl.seen) <= limit + 1e-12
    assert max(float(np.max(np.abs(s))) for s in ctrl.seen[1:]) == pytest.approx(limit, rel=1e-6)
    assert m["saturated_steps"] == m["steps"] == len(xy) - 1
    # the robot drove straight on at the limit: 1 m/s for every step
    assert run.poses[-1, 0] - run.poses[0, 0] == pytest.approx(limit * 0.1 * (len(xy) - 1), rel=1e-6)
    assert m["max_abs_wheel_speed_mps"] == pytest.approx(2.0)  # (what was commanded, as documented)


def test_a_command_within_the_limit_is_applied_as_it_is():
    params = RobotParams()
    xy = np.column_stack([np.arange(0.0, 3.0, 0.05), np.zeros(60)])

    class Half(Greedy):
        def command(self, pose, ref_pose, ref_speeds, measured):
            super().command(pose, ref_pose, ref_speeds, measured)
            return np.array([0.5, 0.5]), False

    run = simulate(xy, 0.1, params, Half())
    assert np.array_equal(run.applied, run.commands) and not run.saturated.any()
