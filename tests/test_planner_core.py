"""Core properties of the QOPSO planner on seeded random maps (no ROS)."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from mrnav_sim.model.geometry import Circle, min_segment_distance, min_signed_distance, point_segment_distance, wall_distance
from mrnav_sim.model.kinematics import reference_wheel_speeds
from mrnav_sim.model.scenario import load_scenario, parse_scenario
from mrnav_planner.path import pso
from mrnav_planner.path.clearance import SafeModel, polyline_length
from mrnav_planner.config import PlannerConfig
from mrnav_planner.planner import PlanningError, plan
from mrnav_planner.randmaps import random_document, random_scenario
from mrnav_planner.path.tighten import tighten
from mrnav_planner.path.timing import arc_length_profile

DATA = Path(__file__).parent / "data" / "planner"
CONFIG = Path(__file__).resolve().parents[1] / "config"

# (seed, workspace size, robots): a spread of sizes and robot counts, kept small for runtime
MAPS = [(1, 5.0, 1), (2, 7.0, 2), (3, 10.0, 1), (4, 7.0, 3), (5, 5.0, 2), (6, 10.0, 2)]


def _check_reference(scn, r, task):
    """Assert every property a returned reference must have (exact geometry from mrnav_sim)."""
    xy = r.reference.xy
    R = scn.safety_radius
    assert np.allclose(xy[0], task.start, atol=1e-9), "reference must start at the start"
    assert np.allclose(xy[-1], task.goal, atol=1e-9), "reference must end at the goal"
    # exact clearance of the dense polyline: every segment, every obstacle, every wall
    assert float(np.min(wall_distance(scn.workspace.bounds, xy))) >= R - 1e-9
    if scn.obstacles:
        obs = list(scn.obstacles)
        assert float(np.min(min_segment_distance(obs, xy[:-1], xy[1:]))) >= R - 1e-9
        assert float(np.min(min_signed_distance(obs, xy))) >= R - 1e-9
    # timing: one sample every T, stamped start_delay + k T
    dt = scn.sample_time
    assert np.allclose(np.diff(r.reference.t), dt)
    assert math.isclose(r.reference.t[0], r.start_delay_s)
    # wheel speeds within the limit (the speeds that make Eqs. 1-3 pass through the samples)
    _, wheels = reference_wheel_speeds(xy, dt, scn.robot, initial_yaw=float(r.reference.yaw[0]))
    assert float(np.max(np.abs(wheels))) <= scn.robot.max_wheel_speed + 1e-9
    # gentle start and stop: the first and last steps are much shorter than a nominal step
    steps = np.hypot(*np.diff(xy, axis=0).T)
    assert steps[0] < 0.2 * scn.nominal_speed * dt and steps[-1] < 0.2 * scn.nominal_speed * dt
    assert float(np.max(steps)) <= scn.nominal_speed * dt * (1 + 1e-6)
    # heading is the tangent: it matches the chord direction on moving samples
    chord = np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0]))
    moving = steps > 1e-4
    err = np.abs((r.reference.yaw[1:][moving] - chord[moving] + np.pi) % (2 * np.pi) - np.pi)
    assert float(np.max(err)) < 0.2
    assert math.isclose(r.length_m, polyline_length(xy), rel_tol=1e-9)


def _timed_positions(r, dt: float, horizon: int) -> np.ndarray:
    """Where robot ``r`` is at steps 0..horizon-1 [m], built here from its reference alone: at its start
    until its delay has passed, then sample by sample, then parked at its goal."""
    delay = int(round(r.start_delay_s / dt))
    k = np.arange(horizon)
    return r.reference.xy[np.clip(k - delay, 0, len(r.reference.xy) - 1)]


def _check_apart(scn, p):
    # Independent of mrnav_planner.fleet.multirobot: positions from the references and delays, and the exact closest
    # approach over every step (both robots move on straight chords between samples: the distance of the origin
    # to the segment of their difference, mrnav_sim.model.geometry).
    need = 2 * scn.robot.radius + scn.clearance
    dt = scn.sample_time
    for i in range(len(p.robots)):
        for j in range(i + 1, len(p.robots)):
            a, b = p.robots[i], p.robots[j]
            horizon = max(int(round(r.start_delay_s / dt)) + len(r.reference.t) for r in (a, b)) + 1
            d = _timed_positions(a, dt, horizon) - _timed_positions(b, dt, horizon)
            closest = point_segment_distance(np.zeros_like(d[:-1]), d[:-1], d[1:])
            parked = min(math.dist(u, v) for u in (a.reference.xy[0], a.reference.xy[-1])
                         for v in (b.reference.xy[0], b.reference.xy[-1]))
            # between samples the chords may dip a fraction of a millimetre below the sampled minimum
            assert float(np.min(closest)) >= min(need, parked - 1e-3) - 1e-3, (a.name, b.name)


@pytest.mark.parametrize("seed,size,robots", MAPS)
def test_random_map_references_have_every_property(seed, size, robots):
    scn = random_scenario(seed, size, robots)
    assert len(scn.robots) == robots
    p = plan(scn, seed=seed)
    assert [r.name for r in p.robots] == scn.robot_names
    for r, task in zip(p.robots, scn.robots):
        _check_reference(scn, r, task)
        assert r.qo_waypoints[0].tolist() == list(task.start) and r.qo_waypoints[-1].tolist() == list(task.goal)
        assert len(r.cost_history) == r.iterations + 1
        assert all(b <= a + 1e-12 for a, b in zip(r.cost_history, r.cost_history[1:])), "best cost never rises"
    _check_apart(scn, p)


def test_paper_mission_plans_all_three_robots():
    scn = load_scenario(CONFIG / "paper_three_robots.yaml")
    p = plan(scn, seed=0)
    for r, task in zip(p.robots, scn.robots):
        _check_reference(scn, r, task)
        # the straight line is blocked, so the path is longer than it, but not absurdly
        straight = math.dist(task.start, task.goal)
        assert straight < r.length_m < 1.3 * straight
    _check_apart(scn, p)


def test_same_seed_same_plan_and_other_config_is_respected():
    scn = random_scenario(2, 7.0, 2)
    a, b = plan(scn, seed=11), plan(scn, seed=11)
    for ra, rb in zip(a.robots, b.robots):
        assert np.array_equal(ra.reference.xy, rb.reference.xy)
        assert ra.cost_history == rb.cost_history and ra.start_delay_s == rb.start_delay_s
    capped = plan(scn, seed=11, config=PlannerConfig(pso_max_iterations=3))
    assert all(r.iterations <= 3 for r in capped.robots)


def test_crossing_robots_are_separated_by_a_start_delay():
    scn = load_scenario(DATA / "crossing.yaml")
    p = plan(scn, config=PlannerConfig(coordination="start_delays"))
    assert p.robots[0].start_delay_s == 0.0
    assert p.robots[1].start_delay_s > 0.0
    assert any("delayed" in n for n in p.robots[1].notes)
    _check_apart(scn, p)


def test_the_start_delay_planner_refuses_a_swap_rather_than_drive_the_robots_through_each_other():
    # Each robot's goal is the other's start: start delays alone cannot keep them apart on the line between. The
    # former planner lowered the distance it kept to just under that of the robots' parked places (here 0 m), so it
    # returned a plan whose robots met head-on; it must say it cannot (the space-time planner swaps them).
    from mrnav_planner.fleet.multirobot import required_separation

    scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / "swap_two_robots.yaml")
    need = 2 * scn.robot.radius + scn.clearance
    a, b = np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[1.0, 0.0], [0.0, 0.0]])
    assert required_separation(a, b, need) == need  # one's start is the other's goal: the full distance
    close = np.array([[0.0, 0.31], [1.0, 0.31]])  # starts and goals 0.31 m apart (a scenario built by hand)
    assert required_separation(a, close, need) == pytest.approx(0.309)
    with pytest.raises(PlanningError, match="cannot be kept"):
        plan(scn, config=PlannerConfig(coordination="start_delays"))
    _check_apart(scn, plan(scn))


def test_crossing_robots_give_way_in_space_and_time():
    # The default coordination: one robot keeps its solo timing, the other gives way (waits, slows
    # down or detours) and is the only one to arrive later than alone.
    scn = load_scenario(DATA / "crossing.yaml")
    p = plan(scn)
    alone = [plan(parse_scenario({**scn.raw, "robots": [dict(r)]})).robots[0] for r in scn.raw["robots"]]
    late = [r.reference.t[-1] > a.reference.t[-1] + 1e-9 for r, a in zip(p.robots, alone)]
    assert sum(late) == 1
    gave_way = p.robots[late.index(True)]
    assert any(("waits" in n or "delayed" in n or "detour" in n) for n in gave_way.notes), gave_way.notes
    _check_apart(scn, p)


def test_enclosed_goal_raises_naming_the_robot():
    scn = load_scenario(DATA / "enclosed_goal.yaml")
    with pytest.raises(PlanningError) as info:
        plan(scn)
    assert info.value.robot == "robot1"
    assert "enclosed" in str(info.value) and "robot1" in str(info.value)


def test_robot_without_corridor_is_named():
    with pytest.raises(PlanningError) as info:
        plan(load_scenario(DATA / "no_corridor.yaml"))
    assert info.value.robot == "robot1"


def test_polynomial_option_gives_y_of_x_or_falls_back_and_stays_safe():
    doc = random_document(3, 7.0, 1)
    doc["obstacles"] = [{"type": "circle", "center": [3.5, 3.4], "radius": 0.6}]
    doc["robots"] = [{"name": "robot1", "start": [0.6, 3.5], "goal": [6.4, 3.5]}]
    scn = parse_scenario(doc)
    p = plan(scn, config=PlannerConfig(smoothing="polynomial"))
    r = p.robots[0]
    _check_reference(scn, r, scn.robots[0])
    if r.curve == "polynomial":
        assert np.all(np.diff(r.reference.x) >= -1e-12)


def test_safe_model_contains_the_inflated_obstacles():
    obstacles = random_scenario(3, 7.0).obstacles
    R = 0.2
    model = SafeModel.build((0, 0, 7, 7), obstacles, R, 32)
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 7, (20000, 2))
    inside_inflated = min_signed_distance(list(obstacles), pts) < R
    assert not np.any(model.points_free(pts) & inside_inflated)
    # corners keep at least R from every obstacle
    assert float(np.min(min_signed_distance(list(obstacles), model.corners))) >= R - 1e-9


def test_tightening_around_one_circle_matches_the_tangent_arc_length():
    # start and goal symmetric about a disc of radius rho: optimum = 2 tangents + arc
    rho, d = 1.0, 3.0
    model = SafeModel.build((-10, -10, 10, 10), [Circle((0.0, 0.0), rho - 0.1)], 0.1, 64)
    path = np.array([[-d, 0.0], [-d, 2.0], [d, 2.0], [d, 0.0]])
    taut = tighten(model, path)
    tangent = math.sqrt(d * d - rho * rho)
    arc = rho * (math.pi - 2 * math.acos(rho / d))
    optimum = 2 * tangent + arc
    assert model.path_free(taut)
    assert optimum <= polyline_length(taut) < optimum * 1.001
    assert polyline_length(taut) < polyline_length(path)


def test_pso_eqs_4_5_seeded_and_monotone():
    def sphere(x):
        return np.sum((x - 0.3) ** 2, axis=1)

    lo, hi = -np.ones(4), np.ones(4)
    a = pso.minimise(sphere, lo, hi, np.random.default_rng(5), max_iterations=50, patience=50)
    b = pso.minimise(sphere, lo, hi, np.random.default_rng(5), max_iterations=50, patience=50)
    assert a.history == b.history and np.array_equal(a.best, b.best)
    assert a.iterations == 50 and len(a.history) == 51
    assert all(y <= x for x, y in zip(a.history, a.history[1:]))
    assert a.cost < 1e-3 and np.allclose(a.best, 0.3, atol=0.05)
    # x0 is particle 0: the result is never worse than it
    c = pso.minimise(sphere, lo, hi, np.random.default_rng(1), x0=np.full(4, 0.3), max_iterations=1)
    assert c.cost == pytest.approx(0.0)


def test_speed_profile_starts_and_ends_at_rest_and_covers_the_length():
    s = arc_length_profile(2.0, 0.1, 0.15, 1.0)
    assert s[0] == 0.0 and s[-1] == 2.0
    v = np.diff(s) / 0.1
    assert np.all(v >= -1e-12) and v.max() <= 0.15 + 1e-9
    assert v[0] < 0.01 and v[-1] < 0.01
    short = arc_length_profile(0.05, 0.1, 0.15, 1.0)
    assert short[-1] == 0.05 and np.all(np.diff(short) >= 0)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError):
        PlannerConfig(qo_radius_step=0.0)
    with pytest.raises(ValueError):
        PlannerConfig(smoothing="bezier")
    with pytest.raises(ValueError):
        PlannerConfig(pso_particles=0)


def test_start_equal_to_goal_holds_the_start():
    doc = random_document(1, 5.0, 1)
    doc["robots"] = [{"name": "robot1", "start": [0.5, 0.5, 1.0], "goal": [0.5, 0.5]}]
    r = plan(parse_scenario(doc)).robots[0]
    assert r.length_m == 0.0 and np.allclose(r.reference.xy, [[0.5, 0.5], [0.5, 0.5]])
    assert np.allclose(r.reference.yaw, 1.0)


@pytest.mark.parametrize("seed", [11, 12])
def test_tightening_that_skips_settled_vertices_equals_trying_every_vertex(seed):
    # Quarter-orbit paths on random maps with discs added (robots parked at their goals), as the detours
    # build them: skipping the vertices already found to stay gives the very same taut path.
    from mrnav_planner.path import quarter_orbits

    scn = random_scenario(seed, 10.0, 2, 10)
    rng = np.random.default_rng(seed)
    base = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + 0.02, 32)
    model = base.with_discs(rng.uniform(1, 9, (12, 2)), 0.4)
    tried = 0
    for _ in range(40):
        a, b = rng.uniform(0.6, 9.4, (2, 2))
        if not (model.points_free(a[None])[0] and model.points_free(b[None])[0]):
            continue
        try:
            qo = quarter_orbits.search(model, a, b, 0.1)
        except quarter_orbits.NoPathError:
            continue
        path = quarter_orbits.simplify(model, qo.path)
        fast, plain = tighten(model, path), tighten(model, path, remember=False)
        assert np.array_equal(fast, plain)
        tried += len(path) > 3 and not np.array_equal(fast, path)
    assert tried >= 3, "the test needs paths with several vertices that move"


@pytest.mark.parametrize("workers", [1, 2])
def test_every_robot_without_a_path_is_named(workers):
    """A wall with a gap too narrow for any robot: both robots have no path, and the error names both (it named
    the first only), in this process and from the forked workers alike."""
    from mrnav_planner.config import PlannerConfig

    scn = parse_scenario({
        "name": "blocked", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 4.0, "ymax": 3.0},
        "obstacles": [{"type": "rectangle", "min": [1.9, 0.0], "max": [2.1, 1.35]},
                      {"type": "rectangle", "min": [1.9, 1.65], "max": [2.1, 3.0]}],
        "robots": [{"name": "r1", "start": [0.5, 1.5], "goal": [3.5, 1.5]},
                   {"name": "r2", "start": [0.5, 0.5], "goal": [3.5, 2.5]},
                   {"name": "r3", "start": [0.5, 2.5], "goal": [1.5, 2.5]}]})  # r3 stays on its side: fine
    with pytest.raises(PlanningError) as info:
        plan(scn, config=PlannerConfig(solo_workers=workers, solo_workers_from=2))
    assert info.value.robot == "r1"
    assert "robot r2 has none either" in info.value.reason and "r3" not in info.value.reason


def test_a_gap_too_narrow_says_the_width_it_needs():
    # a 0.3 m gap between two blocks that span the room: no path, and the reason gives the width a robot needs
    from mrnav_planner.planner import PlanningError, plan

    scn = parse_scenario({"name": "narrow", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 7.0, "ymax": 3.0},
                          "obstacles": [{"type": "rectangle", "min": [3.0, 0.0], "max": [4.0, 1.4]},
                                        {"type": "rectangle", "min": [3.0, 1.7], "max": [4.0, 3.0]}],
                          "robots": [{"name": "robot1", "start": [1.0, 1.5], "goal": [6.0, 1.5]}]})
    with pytest.raises(PlanningError) as info:
        plan(scn, seed=0)
    need = 2.0 * (scn.robot.radius + scn.clearance)
    got = re.search(r"needs more than 2 x \(radius \+ clearance \+ margin\) = ([0-9.]+) m", str(info.value))
    assert got and need < float(got.group(1)) < need + 0.01, str(info.value)


def test_a_robot_slowed_down_without_ever_resting_is_noted():
    """A motion later than its own timing yet never at rest (a detour driven slowly all along) had no note of it: the
    note said nothing of the 45 s it lost."""
    from mrnav_planner import planner
    from mrnav_planner.fleet.coordination import Placed
    from mrnav_planner.fleet.coordinator_setup import as_option
    from mrnav_planner.path import solo

    scn = load_scenario(CONFIG / "swap_two_robots.yaml")
    cfg = PlannerConfig()
    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    singles = solo.solo_paths(scn, cfg, model, [1, 2], None)
    placed = []
    for k, s in enumerate(singles):
        option = as_option(s.timed, s.waypoints, s.curve, s.clearance, "first choice")
        xy = s.timed.xy
        if k == 0:  # robot1 at 80 % of its timing's speed: every sample a little further on, none repeated
            u = np.linspace(0.0, len(xy) - 1, int(1.25 * len(xy)))
            xy = np.column_stack([np.interp(u, np.arange(len(xy)), xy[:, i]) for i in range(2)])
        placed.append(Placed(xy, np.zeros(len(xy)), option, 0))
    result = planner._timed_plan(scn, singles, placed, [], 0.0, 0)
    late = (len(placed[0].xy) - len(singles[0].timed.xy)) * scn.sample_time
    assert f"slows down along its path ({late:.1f} s later than at its own speed, never at rest) to let others " \
           f"pass" in result.robots[0].notes, result.robots[0].notes
    assert not any("slows down" in n for n in result.robots[1].notes), result.robots[1].notes
