"""The timing figures of motions joined from several plans (two phases, moves one robot at a time): where a motion
first moves, how long it rests along the way (a turn in place is no rest; the rest before the first move and after
the last is not counted), and the notes said of it."""

from __future__ import annotations

import numpy as np

from mrnav_planner.joined_motions import first_move, joined_timing_notes, rest_samples


def _motion():
    """Samples 0-2 at rest at the start, 3-4 driving, 5-8 at rest, 9-10 turning in place, 11 driving, 12-16 parked."""
    x = [0.0] * 3 + [0.1, 0.2] + [0.2] * 4 + [0.2, 0.2] + [0.3] + [0.3] * 5
    yaw = [0.0] * 9 + [0.5, 1.0] + [1.0] * 6
    return np.column_stack([x, np.zeros(len(x))]), np.array(yaw)


def test_the_rest_between_the_first_and_the_last_move_is_counted_and_a_turn_in_place_is_not_rest():
    xy, yaw = _motion()
    assert rest_samples(xy, yaw) == 4  # the steps 4->5 .. 7->8 hold still; 8->9, 9->10 turn (no rest); 11-> parked
    assert rest_samples(xy, np.zeros(len(xy))) == 6  # without the turn, its two steps are rest too
    assert rest_samples(np.zeros((5, 2)), np.zeros(5)) == 0  # never moves: no rest along a way


def test_the_first_move_is_the_last_sample_before_it_and_a_turn_in_place_counts_as_a_move():
    xy, yaw = _motion()
    assert first_move(xy, yaw) == 2
    turn_first = yaw.copy()
    turn_first[1:] += 0.1  # turns from sample 1 on, before it drives
    assert first_move(xy, turn_first) == 0
    assert first_move(np.zeros((4, 2)), np.zeros(4)) == 0  # never moves


def test_the_notes_say_the_rest_and_the_start_delay_in_seconds():
    xy, yaw = _motion()
    notes = joined_timing_notes(xy[2:], yaw[2:], 2, 0.1)
    assert notes == ["waits along its way (0.4 s at rest in all, turns in place not counted) to let others pass",
                     "start delayed by 0.2 s to keep clear of other robots"]
    assert joined_timing_notes(np.array([[0.0, 0.0], [0.1, 0.0]]), np.zeros(2), 0, 0.1) == []
