"""fleet/move_schedule.py: moves valid one after the other, each started as early as the moves before it allow."""
import numpy as np

from mrnav_planner.fleet.move_schedule import schedule
from mrnav_planner.fleet.separation import first_conflict

D = 0.35  # [m] 2 radii + clearance


def _line(a, b, samples):
    """A straight move from a to b in ``samples`` steps, (samples + 1, 2) [m], and its heading (samples + 1,)."""
    xy = np.linspace(a, b, samples + 1)
    return xy, np.full(samples + 1, np.arctan2(b[1] - a[1], b[0] - a[0]))


def _check(motions):
    for i, m in enumerate(motions):
        assert first_conflict(m[0], [o[0] for o in motions[i + 1:]], D) is None


def test_moves_whose_ways_are_apart_run_at_once():
    starts = [((0.0, 0.0), 0.0), ((0.0, 2.0), 0.0)]
    m0, m1 = _line((0.0, 0.0), (3.0, 0.0), 30), _line((0.0, 2.0), (3.0, 2.0), 30)
    got = schedule(starts, [(0, *m0), (1, *m1)], D)
    _check(got)
    assert len(got[0][0]) == 31 and len(got[1][0]) == 31, "the second move starts at t = 0, not after the first"
    assert np.allclose(got[1][0], m1[0])


def test_a_move_across_another_waits_just_long_enough():
    # robot 1 crosses robot 0's way north to south at x = 0.5 (0.2 m a sample) once robot 0 (0.1 m a sample) has
    # gone east past it: set off at once, it would meet robot 0 there
    starts = [((0.0, 0.0), 0.0), ((0.5, 1.0), -np.pi / 2)]
    m0 = _line((0.0, 0.0), (3.0, 0.0), 30)
    m1 = _line((0.5, 1.0), (0.5, -1.0), 10)
    assert first_conflict(m1[0], [m0[0]], D) is not None
    got = schedule(starts, [(0, *m0), (1, *m1)], D)
    _check(got)
    wait = int(np.sum(np.all(got[1][0][1:] == got[1][0][:-1], axis=1)))
    assert 0 < wait < 30, "it need not wait for robot 0's whole move"
    # one sample sooner meets robot 0
    sooner = np.vstack([got[1][0][:wait], m1[0][1:]])
    assert first_conflict(sooner, [got[0][0]], D) is not None
    assert np.allclose(got[1][0][wait:], m1[0]) and np.allclose(got[1][1][wait:][1:], m1[1][1:])


def test_a_robot_moves_again_only_after_its_move_before_and_the_order_holds():
    # robot 0 goes east out of robot 1's way (slowly), robot 1 takes its place (fast), robot 0 goes on north:
    # set off at once, robot 1 would catch robot 0 up; it leaves 4 samples later (robot 0's gap (s + 10) / 40 m when
    # robot 1 arrives at 1.0 m)
    starts = [((1.0, 0.0), 0.0), ((0.0, 0.0), 0.0)]
    a, b = _line((1.0, 0.0), (2.0, 0.0), 40), _line((2.0, 0.0), (2.0, 1.0), 10)
    c = _line((0.0, 0.0), (1.0, 0.0), 10)
    got = schedule(starts, [(0, *a), (1, *c), (0, *b)], D)
    _check(got)
    assert np.allclose(got[0][0], np.vstack([a[0], b[0][1:]])), "robot 0's second move follows its first at once"
    assert np.allclose(got[0][0][-1], (2.0, 1.0)) and np.allclose(got[1][0][-1], (1.0, 0.0))
    first_step = int(np.flatnonzero(np.any(got[1][0][1:] != got[1][0][:-1], axis=1))[0])
    assert first_step == 4, "robot 1 sets off behind robot 0 as soon as it would not catch it up, not at its end"
