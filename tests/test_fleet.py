"""Fleet simulator core: missing commands, watchdog, saturation counting (pure, no ROS)."""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_sim.sim.fleet import FleetSimulator
from mrnav_sim.model.kinematics import RobotParams

P = RobotParams()


def make(n=2, timeout=0.5):
    return FleetSimulator([f"r{i}" for i in range(n)], np.zeros((n, 3)), P, 0.1, timeout)


def test_missing_command_holds_zero_speed():
    fleet = make()
    fleet.advance(np.array([[0.5, 0.5], [np.nan, np.nan]]))
    assert fleet.state[0, 0] == pytest.approx(0.05)
    assert fleet.state[1, 0] == 0.0
    assert fleet.k == 1 and fleet.time == pytest.approx(0.1)


def test_watchdog_stops_stale_robot_and_releases_on_command():
    fleet = make(timeout=0.5)
    cmd = np.array([[0.5, 0.5], [0.5, 0.5]])
    for k in range(10):
        fleet.note_command(0, fleet.time)
        if k < 2:
            fleet.note_command(1, fleet.time)
        fleet.advance(cmd)
    # Robot 1's last command answered t = 0.1 s; at t = 1.0 s it is stale: stopped and not awaited.
    assert list(fleet.live()) == [True, False]
    x_before = fleet.state[1, 0]
    fleet.advance(cmd)
    assert fleet.state[1, 0] == x_before
    assert fleet.note_command(1, fleet.time) is True  # revived
    assert list(fleet.live()) == [True, True]
    fleet.advance(cmd)
    assert fleet.state[1, 0] > x_before


def test_a_command_stamped_ahead_does_not_keep_its_robot_fresh():
    """One command stamped 100 s ahead (a controller on its own clock) kept the robot fresh for 100 s: when its
    controller then went silent, the watchdog never stopped it, and the lockstep waited for it at every step."""
    fleet = make(timeout=0.5)
    cmd = np.array([[0.5, 0.5], [0.5, 0.5]])
    fleet.note_command(0, fleet.time)
    fleet.note_command(1, fleet.time + 100.0)
    for _ in range(10):  # then neither robot commands again
        fleet.advance(cmd)
    assert list(fleet.live()) == [False, False]


def test_saturation_is_counted_per_robot():
    fleet = make()
    fleet.advance(np.array([[1.5, 1.5], [0.2, 0.2]]))
    fleet.advance(np.array([[0.2, 0.2], [0.2, 0.2]]))
    assert list(fleet.saturated) == [1, 0]
    assert fleet.state[0, 0] == pytest.approx(0.1 + 0.02)


def test_step_of_rounds_stamps_to_steps():
    fleet = make()
    assert fleet.step_of(0.30000000004) == 3
    assert fleet.step_of(0.0) == 0


def test_command_problem_flags_non_finite():
    assert FleetSimulator.command_problem(float("nan"), 0.0)
    assert FleetSimulator.command_problem(0.0, float("inf"))
    assert FleetSimulator.command_problem(0.1, -0.1) is None
