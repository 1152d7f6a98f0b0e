"""Detours beside the place where a waiting robot would meet another one (``Coordinator.meeting``).

A robot that waits for another robot coming its way meets it, had it not waited, somewhere further on than
where its solo timing first meets a robot; with ``meeting`` (the planner's neighbourhood search) the
coordinator also asks for via points beside that place, so the two can pass each other instead of one
waiting for the other.
"""
from __future__ import annotations

import math

import numpy as np

from mrnav_sim.model.kinematics import RobotParams
from mrnav_planner.fleet.coordination import (Coordinator, Settings, Tuned, first_conflict, keep_latest,
                                              meeting_place, option_of)
from mrnav_planner.fleet.traffic import Traffic
from mrnav_planner.path import smoothing
from mrnav_planner.path.timing import time_curve

DT = 0.1
DISTANCE = 0.35


def _line(a, b, n: int) -> np.ndarray:
    return np.column_stack([np.linspace(a[0], b[0], n), np.linspace(a[1], b[1], n)])


def test_the_meeting_place_is_where_the_motion_without_its_longest_wait_first_meets_another_robot():
    # Robot at (0.5, 2) waits 10 s, then drives along +x at 0.015 m a sample; the other drives along -x from
    # (7, 2) from t = 0. Without the wait the gap 6.5 - 0.03 k m closes to the distance at k = 205.
    step = 0.015
    drive = _line((0.5, 2.0), (0.5 + step * 400, 2.0), 401)
    xy = np.vstack([np.repeat(drive[:1], 100, axis=0), drive])
    tuned = Tuned(xy, np.zeros(len(xy)), len(xy) - 1, 100)
    other = _line((7.0, 2.0), (7.0 - step * 400, 2.0), 401)
    got = meeting_place(tuned, [other], DISTANCE)
    assert got is not None and abs(got[1] - 2.0) < 1e-12
    assert abs(got[0] - (0.5 + step * 205)) <= 2 * step
    # with the wait it meets the other later, further left: the place is not where the motion itself meets it
    assert xy[first_conflict(xy, [other], DISTANCE)][0] < got[0] - 0.7  # 10 s at 0.15 m/s, shared by the two
    # no wait: no place; a wait whose skipping meets nobody: no place
    assert meeting_place(Tuned(drive, np.zeros(len(drive)), len(drive) - 1, 0), [other], DISTANCE) is None
    far = other + np.array([0.0, 3.0])
    assert meeting_place(tuned, [far], DISTANCE) is None
    # only the longest wait is left out: a short wait before it stays
    two = np.vstack([np.repeat(drive[:1], 5, axis=0), drive[:50], np.repeat(drive[50:51], 100, axis=0), drive[50:]])
    shifted = meeting_place(Tuned(two, np.zeros(len(two)), len(two) - 1, 105), [other], DISTANCE)
    assert shifted is not None and shifted[0] < got[0]  # 5 samples later on the way: they meet further left


def _option(*points, speed=0.15):
    pts = np.array(points, dtype=float)
    timed = time_curve(smoothing.polyline_curve(pts), DT, speed, RobotParams())
    return option_of(timed.xy, timed.yaw, timed.speed, waypoints=pts)


def test_with_meeting_the_coordinator_asks_for_detours_beside_the_meeting_place_and_passes_earlier():
    # Robot 0 drives along y = 2 to the right. Robot 1 crosses its path early (its solo timing first meets
    # robot 1, near x = 2); robot 2 comes head-on along y = 2 from the right and leaves the line at x = 3:
    # robot 0 waits for it, and would meet it near x = 4.3 without that wait.
    # (robot 2 at 0.09 m/s: its corner at (3, 2) is within the wheel-speed limit at that speed, so its whole
    # timing is; at 0.15 m/s the corner alone would be driven slower and robot 2 would come 25 s sooner)
    first = [_option((0.5, 2.0), (7.0, 2.0)), _option((2.0, 3.9), (2.0, 0.3)),
             _option((7.6, 2.0), (3.0, 2.0), (2.6, 3.0), speed=0.09)]
    asked: list = []

    def detour(i, via, discs, search=True):  # straight legs through the via point
        if via is None:
            return None, False
        asked.append(np.asarray(via, dtype=float))
        o = first[i]
        return _option(o.solo_xy[0], via, o.solo_xy[-1]), False

    cfg = Settings(distance=DISTANCE, dt=DT, max_acceleration=0.25, max_wait=120.0, detour_gain=1.0,
                   detour_offsets=(0.4, 0.8), max_reorders=0, max_detours=30)
    arrivals, vias = {}, {}
    for meeting in (False, True):
        asked.clear()
        coord = Coordinator(first, detour, cfg)
        coord.meeting = meeting
        placed, _, _ = coord.run([1, 2, 0])
        others = [placed[1].xy, placed[2].xy]
        assert first_conflict(placed[0].xy, others, DISTANCE) is None
        arrivals[meeting], vias[meeting] = len(placed[0].xy) - 1, list(asked)
    # the place: on robot 0's line, beyond where its solo timing first meets robot 1
    tuned = Coordinator(first, detour, cfg)._tune(first[0], Traffic([placed[1].xy, placed[2].xy]), 2000)
    assert isinstance(tuned, Tuned) and tuned.waited > 100
    place = meeting_place(tuned, [placed[1].xy, placed[2].xy], DISTANCE)
    clash = first[0].solo_xy[first_conflict(first[0].solo_xy, [placed[1].xy], DISTANCE)]
    assert place is not None and abs(place[1] - 2.0) < 0.02 and place[0] > clash[0] + 1.5

    def beside(v):
        return math.dist(v, place) <= 0.8 + 1e-9

    assert not any(beside(v) for v in vias[False])
    assert any(beside(v) for v in vias[True])
    assert arrivals[True] < arrivals[False]


def test_remembered_placements_are_kept_per_rule():
    # keep_latest keeps the latest four of each rule, oldest first, and the coordinator reuses only those of
    # the rule it places with
    entries = [{"meeting": k % 3 == 0, "n": k} for k in range(12)]
    keep_latest(entries)
    assert [e["n"] for e in entries if e["meeting"]] == [0, 3, 6, 9]
    assert [e["n"] for e in entries if not e["meeting"]] == [5, 7, 8, 10, 11][-4:]
    assert [e["n"] for e in entries] == sorted(e["n"] for e in entries)
    first = [_option((0.5, 2.0), (7.0, 2.0)), _option((2.0, 3.9), (2.0, 0.3))]
    cfg = Settings(distance=DISTANCE, dt=DT, max_acceleration=0.25, max_wait=120.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=0)
    coord = Coordinator(first, lambda i, via, discs, search=True: (None, False), cfg)
    placed, _, _ = coord.run([1, 0])
    assert placed[0].waited > 0
    assert coord.run([1, 0])[0][0] is placed[0]  # the same rule: kept
    coord.meeting = True
    again = coord.run([1, 0])[0][0]
    assert again is not placed[0] and np.array_equal(again.xy, placed[0].xy)  # placed afresh: the same here
    assert coord.run([1, 0])[0][0] is again
    coord.meeting = False
    assert coord.run([1, 0])[0][0] is placed[0]
