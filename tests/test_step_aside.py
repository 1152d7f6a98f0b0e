"""Fleets whose goals are other robots' starts, planned in two phases (mrnav_planner.fleet.step_aside).

A 2 x 2 grid of robots 0.36 m apart (just over 2 radii + clearance) mirrored through its centre: each
robot's goal is the start of the robot diagonally opposite. No attempt of the one-phase planner places
it; stepping aside first, then driving, does.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import step_aside
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.planner import PlanningError, plan

ROBOT = {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0}
DISTANCE = 2 * 0.15 + 0.05
REACH = DISTANCE + step_aside.REACH_EXTRA


def _doc(robots, size=4.0, obstacles=()):
    return {"name": "step-aside", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": size, "ymax": size},
            "sample_time": 0.1, "robot": ROBOT, "clearance": 0.05, "nominal_speed": 0.15,
            "obstacles": list(obstacles), "robots": robots}


def _mirrored_grid(spacing=0.36, centre=2.0):
    """Four robots on a square of side ``spacing`` round ``centre``, each to the opposite corner."""
    h = spacing / 2
    corners = [(centre - h, centre - h), (centre - h, centre + h), (centre + h, centre - h), (centre + h, centre + h)]
    return [{"name": f"g{k}", "start": list(c), "goal": [2 * centre - c[0], 2 * centre - c[1]]}
            for k, c in enumerate(corners)]


@pytest.fixture
def phases_only(monkeypatch):
    """The plans in two phases as they come: the planner keeps a plan one robot at a time instead where that is
    better (tested by the last test here), so here it makes none."""
    from mrnav_planner import one_at_a_time

    monkeypatch.setattr(one_at_a_time, "plan_moves", lambda *args, **kwargs: (None, "not made in this test"))


def _model(scn, cfg=PlannerConfig()):
    return SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)


def test_blocking_starts_are_the_robots_starting_at_other_robots_goals():
    robots = [{"name": "a", "start": [1.0, 1.0], "goal": [3.0, 1.0]},
              {"name": "b", "start": [3.0, 1.0], "goal": [1.0, 1.0]},  # a swap with a
              {"name": "c", "start": [1.0, 3.0], "goal": [3.0, 3.0]},  # nobody's goal is its start
              {"name": "d", "start": [2.0, 2.0], "goal": [1.0, 3.3]}]  # 0.3 m from c's start: within reach
    scn = parse_scenario(_doc(robots))
    assert step_aside.blocking_starts(scn, REACH) == [0, 1, 2]
    assert step_aside.blocking_starts(scn, 0.29) == [0, 1]


def test_free_places_keep_their_distance_from_goals_starts_each_other_and_obstacles():
    wall = {"type": "rectangle", "min": [0.0, 2.4], "max": [4.0, 2.6]}  # just above the grid: no place there
    scn = parse_scenario(_doc(_mirrored_grid(), obstacles=[wall]))
    model = _model(scn)
    places = step_aside.free_places(scn, model, [0, 1, 2, 3], REACH)
    assert sorted(places) == [0, 1, 2, 3]
    pts = np.array([places[i] for i in range(4)])
    fixed = np.array([r.goal for r in scn.robots] + [r.start for r in scn.robots])
    d = np.hypot(pts[:, None, 0] - fixed[None, :, 0], pts[:, None, 1] - fixed[None, :, 1])
    assert d.min() >= REACH - 1e-12
    between = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1]) + 10 * np.eye(4)
    assert between.min() >= REACH - 1e-12
    assert model.points_free(pts).all()
    assert (model.clearance_bound(pts, 1.0) >= step_aside.SLACK - 1e-12).all()
    # short steps beside the grid (the nearest rings first), not across the room
    steps = np.hypot(*(pts - np.array([r.start for r in scn.robots])).T)
    assert steps.min() >= REACH - 1e-12 and steps.max() <= 2 * REACH + 1e-9, steps
    # the robots below the wall's edge do not step up into it
    assert (pts[:, 1] + scn.safety_radius <= 2.4 + 1e-9).all()


def test_a_robot_with_no_free_place_is_named():
    # a 1.2 m square room: no point is 0.4 m from all four corners of the grid and the walls' safety band
    scn = parse_scenario(_doc(_mirrored_grid(centre=0.6), size=1.2))
    assert step_aside.free_places(scn, _model(scn), [0, 1, 2, 3], REACH) == "g0"


def test_join_holds_the_first_phase_and_starts_the_second_where_it_ended():
    first = (np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]]), np.zeros(3))
    second = (np.array([[0.2, 0.0], [0.2, 0.1]]), np.array([0.0, 1.0]))
    xy, yaw = step_aside.join(first, second, at=4)
    assert np.allclose(xy, [[0, 0], [0.1, 0], [0.2, 0], [0.2, 0], [0.2, 0], [0.2, 0.1]])
    assert np.allclose(yaw, [0, 0, 0, 0, 0, 1])
    assert step_aside.join(first, (second[0] + 0.01, second[1]), at=4) is None  # not where the first ended
    assert step_aside.join(first, second, at=1) is None  # the first phase is not over at its join
    xy, yaw = step_aside.full_motion(2, *second)
    assert np.allclose(xy, [[0.2, 0], [0.2, 0], [0.2, 0], [0.2, 0.1]]) and np.allclose(yaw, [0, 0, 0, 1])


def test_a_tight_mirrored_grid_is_planned_in_two_phases_and_refused_without_them(phases_only):
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(_doc(_mirrored_grid()))
    with pytest.raises(PlanningError) as info:
        plan(scn, config=PlannerConfig(step_aside=False))
    assert "near (" in str(info.value) or "get away from its start" in str(info.value)
    p = plan(scn)
    motions = check_fleet(scn, p)  # starts, goals, speeds, accelerations, exact separation of every pair
    assert any("placed in two phases" in n for n in p.notes), p.notes
    at = float(p.notes[0].split("(done at ")[1].split(" s)")[0])
    for r, m, task in zip(p.robots, motions, scn.robots):
        assert "steps aside to (" in r.notes[0], r.notes
        x, y = map(float, r.notes[0].split("steps aside to (")[1].split(")")[0].split(","))
        k = int(round(at / scn.sample_time))
        assert math.dist(m[min(k, len(m) - 1)], (x, y)) < 0.008, "at its place (as the note rounds it) at the join"
        assert min(math.dist((x, y), o.goal) for o in scn.robots) >= REACH - 1e-2  # (the note's rounding)
        # the heading is continuous: no sample turns faster than a turn in place may
        yaw = np.unwrap(r.reference.yaw)
        assert float(np.abs(np.diff(yaw)).max()) <= PlannerConfig().turn_rate * scn.sample_time + 1e-9, r.name
    again = plan(scn)  # the same scenario and seed give the same plan
    assert again.notes == p.notes
    for a, b in zip(p.robots, again.robots):
        assert np.array_equal(a.reference.xy, b.reference.xy) and np.array_equal(a.reference.t, b.reference.t)


def test_a_robot_that_stays_through_the_first_phase_sets_off_facing_along_its_path(phases_only):
    """A robot with no start yaw whose start is no other robot's goal stays through the first phase; it starts
    facing along its path (the second phase's first heading held from the start), so its heading never jumps
    when it sets off (before: the first phase held heading 0, then the reference jumped to its path's 1.5 rad in one
    sample, and the wheel step was 1.5 m/s)."""
    scn = parse_scenario(_doc(_mirrored_grid() + [{"name": "far", "start": [0.5, 0.5], "goal": [0.8, 3.5]}]))
    p = plan(scn)
    assert any("placed in two phases" in n for n in p.notes), p.notes
    far = p.robot("far")
    assert not any("steps aside" in n for n in far.notes), far.notes
    yaw = np.unwrap(far.reference.yaw)
    assert float(np.abs(np.diff(yaw)).max()) <= PlannerConfig().turn_rate * scn.sample_time + 1e-9
    xy = far.reference.xy
    moving = np.flatnonzero(np.hypot(*np.diff(xy, axis=0).T) > 1e-9)
    d = xy[moving[0] + 1] - xy[moving[0]]
    assert abs(math.remainder(float(yaw[0]) - math.atan2(d[1], d[0]), 2 * math.pi)) < 0.1  # faces its first move
    assert far.peak_wheel_step <= 0.06, far.peak_wheel_step  # within max_wheel_acceleration's 0.05 m/s a sample


def _strip(robots):
    """A 0.6 m wide, 6 m long strip, one robot wide: robots going opposite ways cannot pass."""
    doc = _doc(robots, size=6.0)
    doc["workspace"]["ymax"] = 0.6
    return parse_scenario(doc)


def test_two_phases_are_tried_only_where_a_start_is_another_robots_goal_and_said_when_they_fail():
    # opposite ways along the strip, no start at a goal: nothing to step aside from, the one-phase error stands
    scn = _strip([{"name": "a", "start": [0.4, 0.3], "goal": [5.0, 0.3]},
                  {"name": "b", "start": [5.6, 0.3], "goal": [1.0, 0.3]}])
    assert step_aside.blocking_starts(scn, REACH) == []
    with pytest.raises(PlanningError) as info:
        plan(scn)
    assert "near (" in str(info.value) and "two phases" not in str(info.value)
    # a swap along it: both step aside (there is room along the strip), but the second phase cannot pass either
    scn = _strip([{"name": "a", "start": [0.4, 0.3], "goal": [5.6, 0.3]},
                  {"name": "b", "start": [5.6, 0.3], "goal": [0.4, 0.3]}])
    assert step_aside.blocking_starts(scn, REACH) == [0, 1]
    assert sorted(step_aside.free_places(scn, _model(scn), [0, 1], REACH)) == [0, 1]
    with pytest.raises(PlanningError) as info:
        plan(scn)
    assert "nor in two phases" in str(info.value) and "robot" in str(info.value).split("nor in two phases")[1]


def _corridor_rooms() -> dict:
    """Two robots swap ends of a 6 m corridor 0.6 m wide with a 1 m x 3 m room at each end (no bay): each start is
    the other's goal, at the room's middle in front of the corridor's mouth."""
    walls = [{"type": "rectangle", "min": [1.0, 0.0], "max": [7.0, 1.2]},
             {"type": "rectangle", "min": [1.0, 1.8], "max": [7.0, 3.0]}]
    doc = _doc([{"name": "west", "start": [0.5, 1.5], "goal": [7.5, 1.5]},
                {"name": "east", "start": [7.5, 1.5], "goal": [0.5, 1.5]}], obstacles=walls)
    doc["workspace"] = {"xmin": 0.0, "ymin": 0.0, "xmax": 8.0, "ymax": 3.0}
    return doc


def test_places_out_of_the_other_robots_way_are_chosen_given_their_paths():
    """The nearest place of a robot at a corridor's mouth is the mouth itself (the least way round), right in the way
    of the robot coming through; given the robots' paths, ``free_places`` chooses one at least the reach from every
    other robot's path, farther out in the room."""
    scn = parse_scenario(_corridor_rooms())
    model = _model(scn)
    movers = step_aside.blocking_starts(scn, REACH)
    assert movers == [0, 1]
    near = step_aside.free_places(scn, model, movers, REACH)
    line = np.column_stack([np.linspace(0.5, 7.5, 701), np.full(701, 1.5)])  # both robots' way, straight along y = 1.5
    assert all(np.hypot(*(line - p).T).min() < REACH for p in near.values())  # in each other's way
    paths = [line, line[::-1].copy()]
    aside = step_aside.free_places(scn, model, movers, REACH, paths)
    for i, p in aside.items():
        assert np.hypot(*(paths[1 - i] - p).T).min() >= REACH - 1e-9
        assert math.dist(p, scn.robots[i].start) <= step_aside.RINGS[-1] * REACH + 1e-9
        assert min(math.dist(p, r.goal) for r in scn.robots) >= REACH - 1e-9


def test_a_corridor_swap_whose_nearest_places_block_the_corridor_is_planned_from_places_out_of_the_way(phases_only):
    """The corridor swap of ``_corridor_rooms``: no attempt places it, and its two phases from the nearest places
    fail (each robot steps into the corridor's mouth the other comes out of: exit 3 before); from places out of
    the other's way the fleet is planned, every property of a coordinated plan kept, each robot stepping aside in
    its room."""
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(_corridor_rooms())
    p = plan(scn)
    check_fleet(scn, p)
    assert any("placed in two phases" in n for n in p.notes), p.notes
    line = np.column_stack([np.linspace(0.5, 7.5, 701), np.full(701, 1.5)])  # the corridor's line, start to start
    for r in p.robots:
        x, y = map(float, r.notes[0].split("steps aside to (")[1].split(")")[0].split(","))
        assert x < 1.0 or x > 7.0, r.notes[0]  # in its room
        assert np.hypot(*(line - (x, y)).T).min() >= REACH - 1e-2, r.notes[0]  # out of the other's way (note rounds)


def test_no_detour_turns_back_on_the_spot_and_every_wheel_step_stays_within_the_limit(phases_only):
    """A user's scene: the corridor of ``config/corridor_passing_bay.yaml`` with its bay moved to x = 2 to 3 m, placed
    in two phases. A detour via a point 0.35 m beside where robot1 stepped aside made its leg back turn about 146
    degrees there: its own reference stepped a wheel by 0.16 m/s, and its tuning drove the corner at 0.025 m/s with
    yaw rates up to 6.2 rad/s, a wheel command stepping 0.34 m/s where the limit is 0.05 m/s per step
    (``max_wheel_acceleration`` x T). An alternative whose own reference steps a wheel beyond the limit is not built
    (``coordinator_setup.WHEEL_STEP_MARGIN``); the plan keeps every wheel step within it."""
    from test_fleet_coordination import check_fleet

    walls = [{"type": "rectangle", "min": [1.2, 0.0], "max": [6.8, 1.2]},
             {"type": "rectangle", "min": [1.2, 1.8], "max": [2.0, 3.0]},
             {"type": "rectangle", "min": [3.0, 1.8], "max": [6.8, 3.0]},
             {"type": "rectangle", "min": [2.0, 2.5], "max": [3.0, 3.0]}]
    doc = _doc([{"name": "robot1", "start": [0.5, 1.5], "goal": [7.5, 1.5]},
                {"name": "robot2", "start": [7.5, 1.5], "goal": [0.5, 1.5]}], obstacles=walls)
    doc["workspace"] = {"xmin": 0.0, "ymin": 0.0, "xmax": 8.0, "ymax": 3.0}
    scn = parse_scenario(doc)
    p = plan(scn)
    check_fleet(scn, p)
    assert any("placed in two phases" in n for n in p.notes), p.notes
    limit = PlannerConfig().max_wheel_acceleration * scn.sample_time
    for r in p.robots:
        assert r.peak_wheel_step <= limit + 1e-9, (r.name, r.peak_wheel_step, r.notes)


def test_a_two_phase_plans_planning_times_add_up_to_the_whole_planning(monkeypatch, phases_only):
    """The robots' planning times of a plan in two phases add up to the whole planning (the solo paths and the
    attempts that failed before the phases too), as those of a plan in one phase do: ``plan`` printed "planned in
    0.35 s" for a corridor swap that took 3 s. The planner's clock is replaced by one that reads 0 s at the start
    and 100 s from then on (the phases' own plans read it too)."""
    import itertools
    import types

    from mrnav_planner import planner

    reads = itertools.chain([0.0], itertools.repeat(100.0))
    monkeypatch.setattr(planner, "time", types.SimpleNamespace(perf_counter=lambda: next(reads)))
    p = plan(parse_scenario(_corridor_rooms()))
    assert any("placed in two phases" in n for n in p.notes), p.notes
    assert sum(r.planning_time_s for r in p.robots) == pytest.approx(100.0)
    assert len({round(r.planning_time_s - p.robots[0].planning_time_s, 9) for r in p.robots}) <= 2  # an equal share


def test_a_plan_one_robot_at_a_time_is_kept_instead_of_the_phases_where_it_is_better(monkeypatch):
    """The tight mirrored grid: the planner makes both plans and keeps the one robot at a time (17.6 s / 54.5 s
    against the phases' 22.8 s / 76.4 s when written), saying so with the phases' figures; those are the figures of
    the plan in phases, and the kept plan keeps every limit."""
    from mrnav_planner import one_at_a_time
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(_doc(_mirrored_grid()))
    p = plan(scn)
    check_fleet(scn, p)
    assert p.notes[0].startswith("placed one robot at a time (no attempt placed the fleet in one phase, and this "
                                 "beats the plan in phases)"), p.notes
    note = next(n for n in p.notes if n.startswith("kept instead of the plan in phases"))
    phases = [float(v) for v in note.split("(makespan ")[1].split(" s one robot")[0].replace(" s, sum of arrivals ", " ")
              .replace(" s, against ", " ").replace(" s and ", " ").split()]
    ends = [float(r.reference.t[-1]) for r in p.robots]
    assert phases[2:] == pytest.approx([round(max(ends), 1), round(sum(ends), 1)], abs=1e-9)
    assert max(ends) < phases[0] and sum(ends) < phases[1]
    monkeypatch.setattr(one_at_a_time, "plan_moves", lambda *args, **kwargs: (None, "not made"))
    staged = plan(scn)
    assert any("placed in two phases" in n for n in staged.notes), staged.notes
    ends = [float(r.reference.t[-1]) for r in staged.robots]
    assert phases[:2] == pytest.approx([round(max(ends), 1), round(sum(ends), 1)], abs=1e-9)


def test_a_second_phase_notes_fleet_figures_count_from_the_start():
    """A user's two-phase plan said "makespan 15.1 -> 14.8 s" in one note and "makespan 13.5 -> 11.4 s" in the second
    phase's (counted from the join at 3.7 s): its figures are now counted from the start, as the headline's are."""
    from mrnav_planner.phases import from_join

    note = ("1 of 2 re-timings kept: the fleet's speed changes 0.9 -> 0.9 m/s in all; makespan 13.5 -> 11.4 s; sum of "
            "arrivals 30.5 -> 28.4 s")
    assert from_join(note, 3.7, 3) == ("1 of 2 re-timings kept: the fleet's speed changes 0.9 -> 0.9 m/s in all; "
                                       "makespan 17.2 -> 15.1 s; sum of arrivals 41.6 -> 39.5 s")
    assert from_join("placed on attempt 3 (waits 2.0 s)", 3.7, 3) == "placed on attempt 3 (waits 2.0 s)"
    # in the user's plan (three robots shifting along a strip 0.85 m wide): the second phase's last makespan is the
    # joined plan's before the waits were shortened, the first note's
    scn = parse_scenario({"name": "tight-rotation-line", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 2.2,
                                                                        "ymax": 0.85},
                          "robots": [{"name": "a", "start": [0.4, 0.42], "goal": [1.8, 0.42]},
                                     {"name": "b", "start": [1.1, 0.42], "goal": [0.4, 0.42]},
                                     {"name": "c", "start": [1.8, 0.42], "goal": [1.1, 0.42]}]})
    p = plan(scn)
    assert "placed in two phases" in p.notes[0] and "makespan " in p.notes[0], p.notes
    before = float(p.notes[0].split("makespan ")[1].split(" -> ")[0])
    second = [n for n in p.notes if n.startswith("driving to the goals") and "makespan " in n]
    assert second, p.notes
    after = float(second[-1].split("makespan ")[1].split(" -> ")[1].split(" s")[0])
    assert after == pytest.approx(before, abs=0.051), (second[-1], p.notes[0])
