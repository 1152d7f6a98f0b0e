"""The controllers' periodic-status rule (mrnav_controller.control.status_pacing): simulated period and wall floor."""
import math

import pytest

from mrnav_controller.control.status_pacing import StatusPacer, process_wall_period
from mrnav_controller.controller_config import ControllerConfig


def run(pacer: StatusPacer, samples) -> list:
    """Indices of the samples (t sim [s], wall [s], changed) at which a status goes out."""
    out = []
    for k, (t, wall, changed) in enumerate(samples):
        if pacer.due(t, wall, changed):
            pacer.published(t, wall)
            out.append(k)
    return out


def test_without_wall_floor_every_simulated_period():
    steps = [(0.1 * k, 0.001 * k, False) for k in range(31)]  # 100 x real time
    assert run(StatusPacer(1.0, 0.0), steps) == [0, 10, 20, 30]


def test_faster_than_real_time_thins_to_the_wall_period():
    steps = [(0.1 * k, 0.001 * k, False) for k in range(1001)]  # 100 s simulated in 1 s of wall time
    got = run(StatusPacer(1.0, 0.25), steps)
    walls = [steps[k][1] for k in got]
    assert got[0] == 0 and len(got) == 4 + 1  # 0, 0.25, 0.5, 0.75, 1.0 s of wall time
    assert all(b - a >= 0.25 - 1e-12 for a, b in zip(walls, walls[1:]))
    assert all(steps[b][0] - steps[a][0] >= 1.0 - 1e-9 for a, b in zip(got, got[1:]))


def test_at_real_time_the_wall_floor_changes_nothing():
    steps = [(0.1 * k, 0.1 * k, False) for k in range(51)]
    assert run(StatusPacer(1.0, 0.25), steps) == run(StatusPacer(1.0, 0.0), steps) == [0, 10, 20, 30, 40, 50]


def test_state_changes_and_unknown_time_never_wait():
    p = StatusPacer(1.0, 10.0)
    steps = [(0.0, 0.0, False), (0.1, 0.0, True), (0.2, 0.0, False), (math.nan, 0.0, False), (5.0, 0.0, False),
             (5.1, 0.0, True)]
    assert run(p, steps) == [0, 1, 3, 5]


def test_a_change_restarts_both_clocks():
    steps = [(0.0, 0.0, False), (0.5, 0.5, True), (1.2, 1.2, False), (1.5, 1.5, False)]
    assert run(StatusPacer(1.0, 0.25), steps) == [0, 1, 3]


@pytest.mark.parametrize("bad", [-0.1, math.inf, math.nan])
def test_bad_wall_period_refused(bad):
    with pytest.raises(ValueError, match="status_wall_period"):
        ControllerConfig(status_wall_period=bad)


def test_many_controllers_in_one_process_stretch_their_wall_period():
    assert process_wall_period(0.25, 3, 40.0) == 0.25  # the paper mission: unchanged
    assert process_wall_period(0.25, 100, 40.0) == 2.5  # 100 composed: 40 periodic statuses per wall second
    assert process_wall_period(0.25, 100, 0.0) == 0.25  # no limit
    pacer = StatusPacer(1.0, process_wall_period(0.25, 100, 40.0))
    sent = []
    for k in range(100):  # 10 s of wall time at 10x real time, a sample every 0.1 s of wall time
        wall = 0.1 * k
        if pacer.due(10.0 * wall, wall, False):
            pacer.published(10.0 * wall, wall)
            sent.append(wall)
    assert len(sent) == 4  # one status per 2.5 s, not one per 0.25 s
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="status_wall_rate"):
            ControllerConfig(status_wall_rate=bad)
