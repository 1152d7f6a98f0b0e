"""Fleets planned one robot at a time on a roadmap (mrnav_planner.fleet.pebbles, mrnav_planner.one_at_a_time).

A T-junction of corridors one robot wide: a and b swap the corridor's ends, c comes down from the stem's end to
d's start, d goes up to c's. The stem is the only place to wait in, and it must be emptied before it is used:
no priority order of one phase places the four, nor do two phases. One robot moving at a time, in the order the
roadmap search finds, does.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from mrnav_sim.model.geometry import point_segment_distance
from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import pebbles, step_aside
from mrnav_planner.path import solo
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.planner import PlanningError, plan

ROBOT = {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0}
DISTANCE = 2 * 0.15 + 0.05
REACH = DISTANCE + step_aside.REACH_EXTRA
TEE = [{"type": "rectangle", "min": [0.0, 0.0], "max": [8.0, 1.2]},   # below the corridor (y 1.2 .. 1.8)
       {"type": "rectangle", "min": [0.0, 1.8], "max": [3.7, 5.0]},   # left of the stem (x 3.7 .. 4.3)
       {"type": "rectangle", "min": [4.3, 1.8], "max": [8.0, 5.0]}]   # right of the stem
TEE_ROBOTS = [{"name": "a", "start": [0.5, 1.5], "goal": [7.5, 1.5]},
              {"name": "b", "start": [7.5, 1.5], "goal": [0.5, 1.5]},
              {"name": "c", "start": [4.0, 4.5], "goal": [1.0, 1.5]},
              {"name": "d", "start": [1.0, 1.5], "goal": [4.0, 4.5]}]


def _scenario(robots, obstacles=TEE, size=(8.0, 5.0)):
    return parse_scenario({"name": "tee", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": size[0], "ymax": size[1]},
                           "sample_time": 0.1, "robot": ROBOT, "clearance": 0.05, "nominal_speed": 0.15,
                           "obstacles": list(obstacles), "robots": robots})


def _roadmap(scn):
    cfg = PlannerConfig()
    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    singles = solo.solo_paths(scn, cfg, model, [0] * len(scn.robots), None)
    rm = pebbles.roadmap(model, [r.start for r in scn.robots], [r.goal for r in scn.robots],
                         [s.timed.xy for s in singles], lanes=pebbles.lane_offsets(DISTANCE, REACH))
    return model, rm


def _check_moves(scn, rm, moves):
    """Every move keeps DISTANCE from the robots standing still, on its nodes and its segments; every stop is REACH
    from the others (DISTANCE at a robot's goal); the last configuration is the goals. Measured here, not with the
    search's own tables."""
    pos = [np.asarray(r.start, dtype=float) for r in scn.robots]
    edges = {tuple(e) for e in rm.edges.tolist()}
    for m in moves:
        assert math.dist(rm.nodes[m.path[0]], pos[m.robot]) < 1e-9, "a move starts where its robot stands"
        others = np.array([p for j, p in enumerate(pos) if j != m.robot])
        for a, b in zip(m.path[:-1], m.path[1:]):
            assert (min(a, b), max(a, b)) in edges, "a move follows the roadmap's edges"
            gap = point_segment_distance(others, np.repeat(rm.nodes[a][None], len(others), axis=0),
                                         np.repeat(rm.nodes[b][None], len(others), axis=0))
            assert gap.min() >= DISTANCE - 1e-9, (scn.robots[m.robot].name, rm.nodes[a], rm.nodes[b])
        stop = rm.nodes[m.path[-1]]
        at_goal = m.path[-1] == rm.goals[m.robot]
        assert np.hypot(*(others - stop).T).min() >= (DISTANCE if at_goal else REACH) - 1e-9
        pos[m.robot] = stop
    assert all(math.dist(p, r.goal) < 1e-9 for p, r in zip(pos, scn.robots))


def test_the_roadmap_holds_the_starts_and_goals_and_only_free_segments():
    scn = _scenario(TEE_ROBOTS)
    model, rm = _roadmap(scn)
    for i, r in enumerate(scn.robots):
        assert np.allclose(rm.nodes[rm.starts[i]], r.start) and np.allclose(rm.nodes[rm.goals[i]], r.goal)
    assert rm.starts[2] == rm.goals[3] and rm.starts[3] == rm.goals[2], "a start at another's goal is one node"
    assert model.points_free(rm.nodes).all()
    assert model.segments_free(rm.nodes[rm.edges[:, 0]], rm.nodes[rm.edges[:, 1]]).all()
    d = np.hypot(*(rm.nodes[:, None] - rm.nodes[None]).transpose(2, 0, 1))
    d[np.diag_indices(len(d))] = np.inf
    fixed = set(rm.starts) | set(rm.goals)
    rest = [k for k in range(len(d)) if k not in fixed]
    assert d[np.ix_(rest, range(len(d)))].min() >= pebbles.SPACING - 1e-9
    assert (rm.nodes[:, 1] > 3.0).any(), "the stem is on the roadmap"


def test_the_tee_junction_is_solved_one_robot_at_a_time_and_every_move_keeps_the_others_apart():
    scn = _scenario(TEE_ROBOTS)
    _model, rm = _roadmap(scn)
    moves = pebbles.solve(rm, DISTANCE, REACH)
    assert not isinstance(moves, str), moves
    _check_moves(scn, rm, moves)
    # somebody waits in the stem (above the corridor) while others pass below it
    assert any(rm.nodes[m.path[-1]][1] > 1.8 and m.path[-1] != rm.goals[m.robot] for m in moves)
    fewer = pebbles.simplify(rm, moves, DISTANCE, REACH)
    _check_moves(scn, rm, fewer)
    assert len(fewer) <= len(moves)
    assert all(a.robot != b.robot for a, b in zip(fewer[:-1], fewer[1:])), "a robot's moves in a row are one"


def test_simplify_drops_a_stop_nobody_needs():
    scn = _scenario(TEE_ROBOTS)
    _model, rm = _roadmap(scn)
    moves = pebbles.simplify(rm, pebbles.solve(rm, DISTANCE, REACH), DISTANCE, REACH)
    # first, b drives 1.5 m west and back for nothing
    b = 1
    near = int(np.argmin(np.where(np.abs(rm.nodes[:, 1] - 1.5) < 1e-6, np.abs(rm.nodes[:, 0] - 6.0), np.inf)))
    out = pebbles.replay(rm, [pebbles.Move(b, (rm.starts[b], near)), pebbles.Move(b, (near, rm.starts[b]))] + moves,
                         DISTANCE, REACH)
    assert out is not None and len(out) == len(moves) + 2
    _check_moves(scn, rm, out)
    again = pebbles.simplify(rm, out, DISTANCE, REACH)
    _check_moves(scn, rm, again)
    assert len(again) <= len(moves)


def test_a_corridor_without_a_place_to_wait_has_no_order_of_moves():
    wall = [{"type": "rectangle", "min": [0.0, 0.0], "max": [8.0, 1.2]},
            {"type": "rectangle", "min": [0.0, 1.8], "max": [8.0, 3.0]}]
    scn = _scenario([TEE_ROBOTS[0], TEE_ROBOTS[1]], wall, (8.0, 3.0))
    _model, rm = _roadmap(scn)
    assert pebbles.solve(rm, DISTANCE, REACH) == "no order of moves exists on the roadmap"
    with pytest.raises(PlanningError) as info:
        plan(scn)
    assert "nor one robot at a time on a roadmap of the free space: no order of moves exists" in str(info.value)


def test_a_search_stopped_by_its_limit_says_so():
    scn = _scenario(TEE_ROBOTS)
    _model, rm = _roadmap(scn)
    assert pebbles.solve(rm, DISTANCE, REACH, limit=3) == "no order of moves found within 3 configurations"


def test_the_planner_drives_the_tee_junction_one_robot_at_a_time_within_every_limit():
    from test_fleet_coordination import check_fleet

    scn = _scenario(TEE_ROBOTS)
    p = plan(scn)
    motions = check_fleet(scn, p)  # starts, goals, speeds, accelerations, exact separation of every pair
    assert any(n.startswith("placed one robot at a time") for n in p.notes), p.notes
    note = next(n for n in p.notes if n.startswith("placed one robot at a time"))
    before, after = note.split("makespan ")[1].split(" s,")[0].split(" -> ")
    assert float(after) < float(before), "the moves scheduled sooner than one after another"
    assert max(len(m) for m in motions) * scn.sample_time == pytest.approx(float(after), abs=0.11)
    stopped = [r for r in p.robots if any("one robot at a time: stops at (" in n for n in r.notes)]
    assert stopped, [r.notes for r in p.robots]
    from mrnav_planner.path.clearance import exact_clearance
    for r in p.robots:  # the distance to the obstacles and walls, not to the discs of the robots standing by
        assert r.clearance_m == pytest.approx(exact_clearance(r.reference.xy, scn.workspace.bounds, scn.obstacles))
    for r in p.robots:  # the heading is continuous and each wheel's step within the limit
        yaw = np.unwrap(r.reference.yaw)
        assert float(np.abs(np.diff(yaw)).max()) <= PlannerConfig().turn_rate * scn.sample_time + 1e-9, r.name
        assert r.peak_wheel_speed <= scn.robot.max_wheel_speed + 1e-9
    k = [m for r, m in zip(p.robots, motions) if r.name == stopped[0].name][0]
    x, y = map(float, next(n for n in stopped[0].notes if "stops at (" in n).split("stops at (")[1]
               .split(")")[0].split(","))
    assert np.hypot(*(k - (x, y)).T).min() < 0.008, "it passes its stop (as the note rounds it)"


def test_a_move_along_the_roadmap_from_corner_to_corner_turns_in_place_and_keeps_clear_of_the_standing_robots():
    """Where the smoothed roadmap path would turn faster than a turn in place, the move drives straight legs between
    the corners it keeps (round the standing robots' discs) and turns in place at each: every heading change within
    turn_rate x T, every sample radius + clearance from the standing robot's disc and the walls, at rest at each
    corner, and the legs through as few corners as keep clear."""
    from mrnav_planner.one_at_a_time import _stopping_at_corners, _turns_within
    from mrnav_planner.path.clearance import exact_clearance
    from mrnav_sim.model.geometry import Circle

    # a robot at (0.5, 0.5) round one standing at (1.0, 1.0) to (1.5, 1.5), through the roadmap's L of 0.25 m steps
    scn = _scenario([{"name": "m", "start": [0.5, 0.5], "goal": [1.5, 1.5]},
                     {"name": "s", "start": [1.0, 1.0], "goal": [1.0, 1.0]}], obstacles=(), size=(2.0, 2.0))
    path = np.array([[0.5, 0.5], [0.75, 0.5], [1.0, 0.5], [1.25, 0.5], [1.5, 0.5], [1.5, 0.75], [1.5, 1.0],
                     [1.5, 1.25], [1.5, 1.5]])
    cfg = PlannerConfig()
    got = _stopping_at_corners(scn, cfg, 0, path)
    xy, yaw = got.reference.xy, got.reference.yaw
    assert np.allclose(xy[0], (0.5, 0.5)) and np.allclose(xy[-1], (1.5, 1.5))
    assert _turns_within(got, cfg, scn.sample_time)
    disc = Circle(center=(1.0, 1.0), radius=scn.robot.radius)
    assert exact_clearance(xy, scn.workspace.bounds, [disc]) >= scn.safety_radius - 1e-9
    # the straight way (0.5, 0.5) -> (1.5, 1.5) passes through the disc; from the start the farthest node seen 0.35 m
    # clear of its centre is (1.5, 0.75) (0.364 m), and from there the goal
    assert got.waypoints.tolist() == [[0.5, 0.5], [1.5, 0.75], [1.5, 1.5]], got.waypoints.tolist()
    at = np.flatnonzero(np.all(np.abs(xy - (1.5, 0.75)) < 1e-9, axis=1))
    assert len(at) > 3, "it stops there"
    first = math.atan2(0.25, 1.0)
    assert math.remainder(float(yaw[0]) - first, 2 * math.pi) == pytest.approx(0.0, abs=1e-9), "facing its first leg"
    turned = math.remainder(float(yaw[at[-1]] - yaw[at[0]]), 2 * math.pi)
    assert turned == pytest.approx(math.pi / 2 - first, abs=1e-6), "turning in place to the second leg"


CROSS = [{"type": "rectangle", "min": [0.0, 0.0], "max": [4.5, 4.5]},     # a corridor 1 m wide along y = 5,
         {"type": "rectangle", "min": [5.5, 0.0], "max": [10.0, 4.5]},    # crossed by another along x = 5
         {"type": "rectangle", "min": [0.0, 5.5], "max": [4.5, 10.0]},
         {"type": "rectangle", "min": [5.5, 5.5], "max": [10.0, 10.0]}]
# two pairs in file at the corridor's dead ends swap ends, each pair in the reverse order: the one behind drives to
# the far end (the front one's goal is on its way), so each pair must change places where the corridors cross
OVERTAKE_ROBOTS = [{"name": "e_back", "start": [9.5, 5.0], "goal": [0.5, 5.0]},
                   {"name": "e_front", "start": [8.9, 5.0], "goal": [1.1, 5.0]},
                   {"name": "w_back", "start": [0.5, 5.0], "goal": [9.5, 5.0]},
                   {"name": "w_front", "start": [1.1, 5.0], "goal": [8.9, 5.0]}]


def test_the_searchs_own_distances_are_the_sparse_dijkstras_exactly():
    """The search's plain Dijkstra (:meth:`pebbles._Search.distances`) gives the very values of scipy's on the same
    open edges (:meth:`pebbles._Search.reachable`), unreachable nodes included, for random configurations."""
    rng = np.random.default_rng(3)
    for robots, obstacles, size in ((TEE_ROBOTS, TEE, (8.0, 5.0)), (OVERTAKE_ROBOTS, CROSS, (10.0, 10.0))):
        _model, rm = _roadmap(_scenario(robots, obstacles, size))
        search = pebbles._Search(rm, DISTANCE, REACH)
        unreachable = 0
        for _ in range(150):
            config = tuple(int(k) for k in rng.choice(len(rm.nodes), size=len(robots), replace=False))
            i = int(rng.integers(len(robots)))
            got, want = search.distances(config, i), search.reachable(config, i)[0]
            assert np.array_equal(got, want), (config, i)
            unreachable += int(np.isinf(got).any())
        assert unreachable > 0, "some configurations cut the roadmap (the comparison covers unreachable nodes)"


def test_pairs_that_must_change_places_in_a_crossed_corridor_are_planned_one_robot_at_a_time():
    """The corridor is 1 m wide: a robot on its middle cannot be passed (the room beside it is 0.30 m, under the
    0.35 m apart), so no priority order nor two phases place the four; on the roadmap the front robots wait in
    the crossing corridor while the ones behind pass. That search needs more configurations than
    :data:`pebbles.MAX_EXPANSIONS` (about 7000): a fleet this small is given more (:func:`pebbles.expansion_limit`)."""
    from test_fleet_coordination import check_fleet

    assert pebbles.expansion_limit(4) > pebbles.MAX_EXPANSIONS
    assert pebbles.expansion_limit(16) == pebbles.MAX_EXPANSIONS
    scn = _scenario(OVERTAKE_ROBOTS, CROSS, (10.0, 10.0))
    p = plan(scn)
    check_fleet(scn, p)  # starts, goals, speeds, accelerations, exact separation of every pair
    assert any(n.startswith("placed one robot at a time") for n in p.notes), p.notes
    # a front robot waits aside in the crossing corridor (|y - 5| beyond the 0.35 m a robot on the middle needs)
    waits = [r for r in p.robots if r.name.endswith("front") and any("stops at (5.00," in n for n in r.notes)]
    assert waits, [r.notes for r in p.robots]


DEAD_END = [{"type": "rectangle", "min": [1.5, 0.0], "max": [9.5, 1.7]},   # a corridor 0.6 m wide (y 1.7 .. 2.3)
            {"type": "rectangle", "min": [1.5, 2.3], "max": [5.0, 4.0]},   # with a bay (x 5 .. 6, up to y 2.9)
            {"type": "rectangle", "min": [6.0, 2.3], "max": [9.5, 4.0]},
            {"type": "rectangle", "min": [5.0, 2.9], "max": [6.0, 4.0]},
            {"type": "rectangle", "min": [9.5, 0.0], "max": [11.0, 4.0]}]  # closed at its east end


def test_a_corridor_between_the_grids_rows_has_nodes_and_a_dead_ends_swap_uses_a_bay_away_from_the_paths():
    """The corridor's band of robot centres (y 1.92 .. 2.08 with the nodes' slack) lies between two rows of the
    0.4 m grid, and the two robots' paths (0.7 m, in the dead end) pass nowhere near the bay: before grid points
    were moved into the free space, the corridor had no node but on those paths and the planner said "no order
    of moves exists" (a fuzz trial). Now the corridor has nodes within an edge's reach of each other, and the swap is planned one robot at
    a time with every property of a coordinated plan, one robot waiting in the bay."""
    from test_fleet_coordination import check_fleet

    scn = _scenario([{"name": "a", "start": [9.0, 2.0], "goal": [8.3, 2.0]},
                     {"name": "b", "start": [8.3, 2.0], "goal": [9.0, 2.0]}], DEAD_END, (12.5, 4.0))
    model, rm = _roadmap(scn)
    assert model.points_free(rm.nodes).all()
    corridor = rm.nodes[(rm.nodes[:, 0] > 1.8) & (rm.nodes[:, 0] < 8.2) & (np.abs(rm.nodes[:, 1] - 2.0) < 0.08)]
    assert len(corridor) >= 14 and np.diff(np.sort(corridor[:, 0])).max() < pebbles.LINK * pebbles.SPACING, corridor
    assert ((rm.nodes[:, 1] > 2.35) & (np.abs(rm.nodes[:, 0] - 5.5) < 0.3)).any(), "a node in the bay"
    moves = pebbles.solve(rm, DISTANCE, REACH)
    assert not isinstance(moves, str), moves
    _check_moves(scn, rm, moves)
    p = plan(scn)
    check_fleet(scn, p)
    assert any(n.startswith("placed one robot at a time") for n in p.notes), p.notes
    waited = [r for r in p.robots for n in r.notes if "stops at (" in n
              and float(n.split("stops at (")[1].split(",")[1].split(")")[0]) > 2.3]
    assert waited, [r.notes for r in p.robots]


@pytest.mark.parametrize("c, size", [(5.5, 11.0), (4.0, 8.0)])
def test_a_junction_of_1_m_arms_with_two_robots_queued_in_each_arm_reversing_their_order_is_planned(c, size):
    """Eight robots, two in file at the end of each arm of a junction of corridors 1 m wide (a robot on an arm's
    middle cannot be passed), each to the opposite arm, the one behind to the far end: no priority order, two
    phases nor bays place them; one robot at a time they do. Centred at 5.5 m (the arms' middles between the
    grid's rows: the grid gives them no lanes of its own) on a roadmap with lanes beside the paths (robots stopped
    on the two lanes are reach apart): without them it has 76 places, one lane per arm, and the search gave up
    after 5000 configurations. Centred at 4 m, on the roadmap without the lanes: with them the search lost its way
    (no order within 5000 configurations; 92 s to find one within 60 000) where without them it finds one at once
    (both from a fuzz trial; :func:`mrnav_planner.one_at_a_time._search` searches both)."""
    from test_fleet_coordination import check_fleet

    robots = []
    for k, d in enumerate(((1, 0), (0, 1), (-1, 0), (0, -1))):
        for j, out in enumerate((c - 0.5, c - 1.1)):
            robots.append({"name": f"r{k}{j}", "start": [c + d[0] * out, c + d[1] * out],
                           "goal": [c - d[0] * out, c - d[1] * out]})
    lo, hi = c - 0.5, c + 0.5
    arms = [{"type": "rectangle", "min": [0.0, 0.0], "max": [lo, lo]},
            {"type": "rectangle", "min": [hi, 0.0], "max": [size, lo]},
            {"type": "rectangle", "min": [0.0, hi], "max": [lo, size]},
            {"type": "rectangle", "min": [hi, hi], "max": [size, size]}]
    scn = _scenario(robots, arms, (size, size))
    p = plan(scn)
    check_fleet(scn, p)  # starts, goals, speeds, accelerations, exact separation of every pair
    assert any(n.startswith("placed one robot at a time") for n in p.notes), p.notes


def test_a_plan_made_one_robot_at_a_time_reports_its_clearance_to_the_walls_not_to_the_other_robots():
    """Two robots 0.36 m apart swap places in an empty room, one robot at a time: each move was planned round the
    other's disc, and its clearance (0.203 m) was reported as the reference's distance to the obstacles and walls
    (a fuzz trial). Every sample is 1 m or more from the walls."""
    scn = _scenario([{"name": "s1", "start": [1.0, 2.0], "goal": [1.36, 2.0]},
                     {"name": "s2", "start": [1.36, 2.0], "goal": [1.0, 2.0]}], (), (5.0, 4.0))
    p = plan(scn)
    assert any(n.startswith("placed one robot at a time") for n in p.notes), p.notes
    for r in p.robots:
        xy = r.reference.xy
        walls = float(np.min([xy[:, 0], 5.0 - xy[:, 0], xy[:, 1], 4.0 - xy[:, 1]]))
        assert walls >= 0.6 and r.clearance_m == pytest.approx(walls), (r.name, r.clearance_m, walls)


def test_a_robot_overtakes_another_in_a_corridor_0_80_m_wide_on_the_narrow_lanes():
    """a drives from behind b to beyond b's goal in a corridor 0.80 m wide without a bay: lanes half ``REACH`` off
    the middle (0.201 m) are not free (they need 0.84 m), lanes half ``DISTANCE`` off (0.176 m) are, and a passes b
    standing on the other one. Before those lanes the roadmap had the middle alone: "no order of moves exists"."""
    from test_fleet_coordination import check_fleet

    wide, narrow = pebbles.lane_offsets(DISTANCE, REACH)
    assert wide > 0.2 > narrow > DISTANCE / 2
    walls = [{"type": "rectangle", "min": [0.0, 0.0], "max": [8.0, 1.6]},
             {"type": "rectangle", "min": [0.0, 2.4], "max": [8.0, 4.0]}]
    scn = _scenario([{"name": "a", "start": [1.0, 2.0], "goal": [7.0, 2.0]},
                     {"name": "b", "start": [1.6, 2.0], "goal": [6.4, 2.0]}], walls, (8.0, 4.0))
    _model, rm = _roadmap(scn)
    offsets = np.round(np.abs(rm.nodes[:, 1] - 2.0), 3)
    assert set(offsets[offsets > 0.01].tolist()) == {round(narrow, 3)}, "the narrow lanes on both sides, no wide one"
    moves = pebbles.solve(rm, DISTANCE, REACH)
    assert not isinstance(moves, str), moves
    _check_moves(scn, rm, moves)
    p = plan(scn)
    motions = check_fleet(scn, p)  # starts, goals, speeds, accelerations, exact separation of every pair
    assert any(n.startswith("placed one robot at a time") for n in p.notes), p.notes
    a, b = (motions[[r.name for r in p.robots].index(n)] for n in "ab")
    k = min(len(a), len(b))
    level = np.flatnonzero(np.abs(a[:k, 0] - b[:k, 0]) < 0.05)  # a abreast of b: on opposite lanes
    assert len(level) and np.all(np.abs(a[level, 1] - b[level, 1]) >= DISTANCE - 1e-6)


def test_both_roadmaps_orders_are_planned_and_the_better_plan_is_kept():
    """Four robots crossing a junction of 1 m arms, each to the far end of the opposite arm: the roadmap with lanes
    and the one without both give an order of moves at once, and the shorter search's order is not the better plan
    (in a fuzz trial, 117.1 s of makespan with the lanes against 105.7 s without; a 4 x 4 grid mirrored in place had
    99.2 s against 77.2 s). Planning the fleet one robot at a time, the planner plans both and keeps the one with
    the smaller makespan. (The planner itself places this fleet in one phase, round a roundabout.)"""
    from mrnav_planner import one_at_a_time

    c, size = 5.0, 10.0
    arms = [{"type": "rectangle", "min": [0.0, 0.0], "max": [c - 0.5, c - 0.5]},
            {"type": "rectangle", "min": [c + 0.5, 0.0], "max": [size, c - 0.5]},
            {"type": "rectangle", "min": [0.0, c + 0.5], "max": [c - 0.5, size]},
            {"type": "rectangle", "min": [c + 0.5, c + 0.5], "max": [size, size]}]
    robots = [{"name": "robot1", "start": [9.5, c], "goal": [0.5, c]},
              {"name": "robot2", "start": [c, 9.5], "goal": [c, 0.5]},
              {"name": "robot3", "start": [0.5, c], "goal": [9.5, c]},
              {"name": "robot4", "start": [c, 0.5], "goal": [c, 9.5]}]
    scn = _scenario(robots, arms, (size, size))
    cfg = PlannerConfig()
    model, _rm = _roadmap(scn)
    paths = [s.timed.xy for s in solo.solo_paths(scn, cfg, model, [0] * len(scn.robots), None)]
    found = one_at_a_time._search(scn, model, paths, DISTANCE, REACH, math.inf)
    assert not isinstance(found, str) and len(found) == 2, found
    (lanes, _), (plain, _) = found
    assert len(lanes.nodes) > len(plain.nodes)
    figures = []
    for rm, got in found:
        driven, why = one_at_a_time._drive(scn, cfg, 0, None, rm, got, "test", time.perf_counter())
        assert driven is not None, why
        figures.append(one_at_a_time._figures(driven))
    assert abs(figures[0][0] - figures[1][0]) > 1.0, figures  # (two different plans)
    p, why = one_at_a_time.plan_moves(scn, cfg, model, 0, None, paths)
    assert p is not None, why
    assert one_at_a_time._figures(p) == pytest.approx(min(figures), abs=1e-6)
