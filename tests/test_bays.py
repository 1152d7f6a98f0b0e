"""Bays: places beside a path in a narrow way where a robot can wait aside, found along the whole path, and the fleet
planner's use of them (two robots that meet in a corridor one robot wide pass where a bay lies off their meeting
place, in one phase), and the words of exit 3 when a wider place lies between the narrow parts.

Core tests (no ROS). Every plan is checked with the exact between-samples separation test of
``test_fleet_coordination.check_fleet``.
"""
from __future__ import annotations

import numpy as np

from mrnav_sim.model.geometry import Rectangle
from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet.bays import bay_points
from mrnav_planner.fleet.head_on import narrow_meeting
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.planner import plan

from test_fleet_coordination import check_fleet

INFLATION = 0.202  # [m] the planner's safety radius (0.15 m radius, 0.05 m clearance, its margin)
DISTANCE = 0.35  # [m] 2 radii + clearance


def _corridor(bay: "tuple[float, float] | None") -> list:
    """A corridor 0.6 m wide (y 1.2 .. 1.8) across an 8 m x 3 m workspace, with a bay 0.7 m deep above x = bay."""
    walls = [{"type": "rectangle", "min": [0.0, 0.0], "max": [8.0, 1.2]}]
    if bay is None:
        return walls + [{"type": "rectangle", "min": [0.0, 1.8], "max": [8.0, 3.0]}]
    a, b = bay
    return walls + [{"type": "rectangle", "min": [0.0, 1.8], "max": [a, 3.0]},
                    {"type": "rectangle", "min": [b, 1.8], "max": [8.0, 3.0]},
                    {"type": "rectangle", "min": [a, 2.5], "max": [b, 3.0]}]


def _model(obstacles) -> SafeModel:
    rects = [Rectangle.from_corners(tuple(o["min"]), tuple(o["max"])) for o in obstacles]
    return SafeModel.build((0.0, 0.0, 8.0, 3.0), rects, INFLATION)


EAST = np.column_stack([np.linspace(0.5, 7.5, 141), np.full(141, 1.5)])


def test_bay_points_lie_in_the_bay_wherever_it_is_along_the_path_and_nowhere_else():
    got = bay_points(_model(_corridor((5.5, 6.5))), EAST, DISTANCE)
    assert len(got) == 2, got  # a 1 m bay holds two robots, 0.35 m apart along it
    for p in got:
        assert 5.5 + INFLATION <= p[0] <= 6.5 - INFLATION and p[1] >= 1.5 + DISTANCE, p
    assert abs(got[0][0] - 6.0) < abs(got[1][0] - 6.0) + 1e-9  # the bay's middle first
    assert np.hypot(*(got[0] - got[1])) >= DISTANCE - 1e-9
    assert bay_points(_model(_corridor(None)), EAST, DISTANCE) == []  # no bay
    # the open: no narrow way, no bay (a path past a lone block)
    open_model = SafeModel.build((0.0, 0.0, 8.0, 3.0), [Rectangle.from_corners((3.0, 0.0), (4.0, 1.2))], INFLATION)
    assert bay_points(open_model, EAST, DISTANCE) == []


def _corridor_with_a_bay_near_one_end():
    """The shipped corridor (config/corridor_passing_bay.yaml: 0.6 m wide, x 1.2 .. 6.8, open ends) with its bay moved
    from the middle, where the two robots meet, to x 2.0 .. 3.0."""
    return parse_scenario({
        "name": "corridor-bay-near-one-end", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 8.0, "ymax": 3.0},
        "obstacles": [{"type": "rectangle", "min": [1.2, 0.0], "max": [6.8, 1.2]},
                      {"type": "rectangle", "min": [1.2, 1.8], "max": [2.0, 3.0]},
                      {"type": "rectangle", "min": [3.0, 1.8], "max": [6.8, 3.0]},
                      {"type": "rectangle", "min": [2.0, 2.5], "max": [3.0, 3.0]}],
        "robots": [{"name": "robot1", "start": [0.5, 1.5], "goal": [7.5, 1.5]},
                   {"name": "robot2", "start": [7.5, 1.5], "goal": [0.5, 1.5]}]})


def test_robots_pass_where_a_bay_lies_off_their_meeting_place():
    # they meet near x = 4, the bay is at x = 2 .. 3. No attempt places them on their own paths, so the fleet is
    # planned in two phases (both robots stepping aside first). Without bay detours the second phase kept right
    # (makespan 106.3 s, sum of arrivals 162.7 s); now one robot waits in the bay (66.8 s, 115.5 s), and braking into
    # it keeps within the wheels' acceleration (a bay timing that would not is not used)
    scn = _corridor_with_a_bay_near_one_end()
    p = plan(scn)
    motions = check_fleet(scn, p)
    in_bay = [i for i, m in enumerate(motions) if np.any(m[:, 1] > 1.8)]
    assert len(in_bay) == 1, "one robot waits in the bay"
    m = motions[in_bay[0]]
    still = np.flatnonzero(np.all(m[1:] == m[:-1], axis=1))
    assert np.any(m[still, 1] > 1.8), "it waits there"
    assert max(len(x) - 1 for x in motions) * scn.sample_time < 100.0
    limit = PlannerConfig().max_wheel_acceleration * scn.sample_time
    assert all(r.peak_wheel_step <= limit + 1e-9 for r in p.robots), [r.peak_wheel_step for r in p.robots]


def test_exit_3_names_the_wider_place_between_the_narrow_parts():
    west = EAST[::-1].copy()
    said = narrow_meeting(EAST, west, _model(_corridor((3.5, 4.5))), DISTANCE)
    assert said is not None and "too narrow to pass" in said and "nowhere along it" not in said, said
    x, y = map(float, said.split("wider place near (")[1].split(")")[0].split(","))
    assert 3.5 <= x <= 4.5 and y == 1.5, said
    said = narrow_meeting(EAST, west, _model(_corridor(None)), DISTANCE)
    assert said is not None and "nowhere along it lets one wait aside" in said and "wider place" not in said


def _three_in_one_bay():
    """Three robots inside the corridor with a 1 m bay at x 3.5 .. 4.5 (``config/corridor_three_one_bay.yaml``'s
    scene): a from the west end east, b from the east end west, c from 6.5 m west to 1.5 m."""
    return parse_scenario({
        "name": "corridor-three-one-bay", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 8.0, "ymax": 3.0},
        "obstacles": _corridor((3.5, 4.5)),
        "robots": [{"name": "a", "start": [0.5, 1.5], "goal": [7.5, 1.5]},
                   {"name": "b", "start": [7.5, 1.5], "goal": [0.5, 1.5]},
                   {"name": "c", "start": [6.5, 1.5], "goal": [1.5, 1.5]}]})


def test_three_robots_in_a_corridor_with_one_bay_one_waits_in_it_first():
    """Three robots inside a corridor one robot wide with one bay: a goes east past b and c, who both go west, and c
    must let b by as well (its goal lies between b and b's goal). The robot placed first never waits for those
    placed after it, so no priority order of one phase places them (exit 3 before): in two phases, c first drives
    into the bay, then every robot drives to its goal, passing there."""
    scn = _three_in_one_bay()
    p = plan(scn)
    motions = check_fleet(scn, p)
    assert any("waiting aside in a bay first" in n for n in p.notes), p.notes
    waiter = [r for r in p.robots if r.notes and r.notes[0].startswith("waits aside in a bay at (")]
    assert len(waiter) == 1, [r.notes for r in p.robots]
    x, y = map(float, waiter[0].notes[0].split("bay at (")[1].split(")")[0].split(","))
    assert 3.5 < x < 4.5 and y >= 1.5 + DISTANCE, (x, y)
    k = [r.name for r in p.robots].index(waiter[0].name)
    assert np.any(np.all(np.abs(motions[k] - (x, y)) <= 0.005 + 1e-9, axis=1)), "it stands at its bay place"
    # the two others need not wait for it to reach the bay: they leave sooner than the first phase ends
    ends = float(waiter[0].notes[0].split("then drives to its goal from ")[1].split(" s")[0])
    assert all(r.start_delay_s < ends - 5.0 for r in p.robots if r is not waiter[0]), [r.start_delay_s for r in p.robots]
    assert any("waits shortened where the others' motions allow" in n for n in p.notes), p.notes


def test_leave_sooner_cuts_a_needless_wait_at_the_join_and_keeps_a_needed_one():
    from mrnav_planner.fleet.separation import first_conflict
    from mrnav_planner.fleet.step_aside import leave_sooner

    def motion(x0, x1, rest, v):  # along y = 0: ``rest`` samples at x0, then to x1 at v [m per sample]
        n = int(round(abs(x1 - x0) / v))
        xy = np.vstack([np.tile([x0, 0.0], (rest, 1)), np.column_stack([np.linspace(x0, x1, n + 1), np.zeros(n + 1)])])
        return xy, np.zeros(len(xy))

    lead = motion(0.0, 4.0, 0, 0.02)  # drives from the start, parks at 4 m at sample 200: nothing to leave
    away = motion(6.0, 8.0, 100, 0.02)  # waits at 6 m till the join (sample 100), then drives off ahead: needlessly
    follow = motion(-1.0, 3.5, 100, 0.04)  # waits behind the lead, then follows it twice as fast to 3.5 m
    got, leave = leave_sooner([lead, away, follow], 100, 0.35, 5)
    assert leave[0] is None and np.array_equal(got[0][0], lead[0])
    assert leave[1] == 0 and len(got[1][0]) == len(away[0]) - 100, "its way is clear from the start"
    # the follower catches the lead up unless it leaves at sample 80 or later (gap 0.02 L - 1.25 m at its arrival)
    assert 80 <= leave[2] < 100 and leave[2] % 5 == 0, leave
    for i, (xy, yaw) in enumerate(got):
        assert first_conflict(xy, [o[0] for q, o in enumerate(got) if q != i], 0.35) is None
        assert np.array_equal(xy[-1], [lead, away, follow][i][0][-1]) and len(yaw) == len(xy)
    # the motion after the rest is the same, only sooner
    k = 100 - leave[2]
    assert np.array_equal(got[2][0][leave[2]:], follow[0][leave[2] + k:])


def needless_wait() -> tuple:
    """(zero, one, motions): robot 0 drives along y = 0 from x = 1 to 4 m (0.01 m per sample: past x = 2.35 m at
    sample 135); robot 1 drives down x = 2 from y = 1.5, waits at y = 0.6 from sample 25 to 225, then crosses y = 0
    slowly (0.005 m per sample): most of the wait is needless (it may go once robot 0 is about past), not all of it.
    ``motions``: both as (xy, yaw) pairs."""
    down = np.linspace(1.5, 0.6, 26)
    across = np.linspace(0.6, -1.0, 321)
    y1 = np.concatenate([down, np.full(200, 0.6), across[1:]])
    one = np.column_stack([np.full(len(y1), 2.0), y1])
    zero = np.column_stack([np.linspace(1.0, 4.0, 301), np.zeros(301)])
    return zero, one, [(zero, np.zeros(len(zero))), (one, np.zeros(len(one)))]


def test_shorter_waits_cut_a_wait_that_outlived_its_reason_and_keep_one_that_has_not():
    from mrnav_planner.fleet.separation import first_conflict
    from mrnav_planner.fleet.step_aside import shorter_waits

    zero, one, motions = needless_wait()
    got = shorter_waits(motions, 0.35, 5)
    assert np.array_equal(got[0][0], zero), "robot 0 never waits"
    xy = got[1][0]
    assert first_conflict(xy, [zero], 0.35) is None and first_conflict(one, [zero], 0.35) is None
    rest = int(np.sum(np.all(xy[1:] == xy[:-1], axis=1)))
    assert 0 < rest < 200 and len(xy) == len(one) - (200 - rest), rest  # shortened, not dropped
    assert np.array_equal(xy[-1], one[-1]) and np.array_equal(xy[:26], one[:26])
    # cut by one more step, it would meet robot 0: the largest cut was taken
    k = 25 + rest
    assert first_conflict(np.vstack([xy[:k - 5], xy[k:]]), [zero], 0.35) is not None


def test_bay_places_try_the_named_robots_first_alone_then_together():
    from mrnav_planner.fleet.step_aside import bay_places

    obstacles = _corridor((3.5, 4.5))
    scn = _three_in_one_bay()
    paths = [EAST, EAST[::-1].copy(), EAST[EAST[:, 0] <= 6.5][::-1].copy()]
    paths[2] = paths[2][paths[2][:, 0] >= 1.5]
    reach = DISTANCE + 0.05
    tries = bay_places(scn, _model(obstacles), paths, [2, 0], reach, 10)
    assert [m for m, _ in tries][:4] == [[2], [0], [2, 0], [1]], tries
    for movers, places in tries:
        assert sorted(places) == sorted(movers)
        for i, (x, y) in places.items():
            assert 3.5 + INFLATION <= x <= 4.5 - INFLATION and y >= 1.5 + DISTANCE, (i, x, y)
        if len(places) == 2:
            (p, q) = places.values()
            assert np.hypot(p[0] - q[0], p[1] - q[1]) >= DISTANCE - 1e-9  # side by side in the bay
    # the nearest bay place along each robot's path first: a (eastwards) the bay's west one, c (westwards) its east one
    single = {m[0]: pl[m[0]] for m, pl in tries if len(m) == 1}
    assert single[0][0] < single[2][0], single
    assert bay_places(scn, _model(_corridor(None)), paths, [2, 0], reach, 10) == []  # no bay, nothing to try
    assert len(bay_places(scn, _model(obstacles), paths, [2, 0], reach, 2)) == 2  # at most ``limit``


def test_bay_tries_stop_once_coordination_time_limit_is_spent(monkeypatch):
    """The one wall-clock guard, ``coordination_time_limit``, bounds the bay tries of a failing fleet as a whole: no try
    begins after it is spent (each try plans the fleet twice)."""
    import types

    from mrnav_planner import phases

    scn = _three_in_one_bay()
    paths = [EAST, EAST[::-1].copy(), EAST[(EAST[:, 0] <= 6.5) & (EAST[:, 0] >= 1.5)][::-1].copy()]
    clock = {"t": 0.0}
    tried = []

    def fails(scn, cfg, seed, progress, movers, places, aside):  # each try "takes" 50 s and fails
        tried.append(list(movers))
        clock["t"] += 50.0
        return None, "no"

    monkeypatch.setattr(phases, "phases_from", fails)
    monkeypatch.setattr(phases, "time", types.SimpleNamespace(perf_counter=lambda: clock["t"]))
    cfg = PlannerConfig(coordination_time_limit=120.0)
    staged, made = phases.in_bay_phases(scn, cfg, _model(_corridor((3.5, 4.5))), 0, None, paths, [2, 0])
    assert staged is None and made == len(tried) == 3, tried  # begun at 0, 50 and 100 s; not at 150 s
    clock["t"], tried[:] = 0.0, []  # a limit not reached: every try is made
    from mrnav_planner.fleet.step_aside import bay_places

    every = bay_places(scn, _model(_corridor((3.5, 4.5))), paths, [2, 0], DISTANCE + 0.05, phases.BAY_TRIES)
    staged, made = phases.in_bay_phases(scn, PlannerConfig(coordination_time_limit=1e4),
                                         _model(_corridor((3.5, 4.5))), 0, None, paths, [2, 0])
    assert staged is None and made == len(tried) == len(every) > 3, (made, tried)
