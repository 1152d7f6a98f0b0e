"""Fleet coordination in space and time: velocity tuning, detours, swaps, rotations, the unsolvable corridor.

Core tests (no ROS). Every plan is checked with the exact between-samples separation test of
:func:`mrnav_planner.fleet.coordination.first_conflict`, independent of the margins the planner uses.
"""
from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml

from mrnav_sim.model.geometry import min_segment_distance, wall_distance
from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds
from mrnav_sim.model.scenario import load_scenario, parse_scenario, task_speed
from mrnav_planner.path import smoothing
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet.coordination import first_conflict
from mrnav_planner.planner import PlanningError, plan
from mrnav_planner.plan import main as plan_main
from mrnav_planner.randmaps import random_document
from mrnav_planner.fleet.velocity_tuning import Blocked, Stations, Tuned, levels_for, tune

CONFIG = Path(__file__).resolve().parents[1] / "config"
DT = 0.1


def _from_t0(r, dt):
    """Positions every T from t = 0 (the robot waits at its start until its reference begins)."""
    k0 = int(round(r.reference.t[0] / dt))
    return np.vstack([np.repeat(r.reference.xy[:1], k0, axis=0), r.reference.xy])


def check_fleet(scn, p, max_acceleration=PlannerConfig().max_acceleration):
    """Every property a coordinated plan must have."""
    dt = scn.sample_time
    need = 2 * scn.robot.radius + scn.clearance
    motions = []
    for r, task in zip(p.robots, scn.robots):
        xy = r.reference.xy
        assert np.allclose(xy[0], task.start, atol=1e-9) and np.allclose(xy[-1], task.goal, atol=1e-9)
        assert np.allclose(np.diff(r.reference.t), dt)
        assert math.isclose(r.reference.t[0], r.start_delay_s, abs_tol=1e-9)
        v = np.hypot(*np.diff(xy, axis=0).T) / dt
        assert float(v.max()) <= task_speed(scn, task) * (1 + 1e-6), r.name
        # one speed level per sample; chords across the polyline's bends differ from the arc by < 0.1 %
        assert float(np.max(np.abs(np.diff(v)))) / dt <= max_acceleration * 1.001, r.name
        # the wheel speeds that drive the reference, its turns in place (the plan's yaws where it stands) included
        _, wheels = reference_wheel_speeds(xy, dt, scn.robot, initial_yaw=float(r.reference.yaw[0]),
                                           turn_yaw=r.reference.yaw)
        assert float(np.max(np.abs(wheels))) <= scn.robot.max_wheel_speed + 1e-9
        rest = np.zeros((1, 2))
        assert r.peak_wheel_step == pytest.approx(float(np.abs(np.diff(np.vstack([rest, wheels, rest]), axis=0)).max()))
        assert float(np.min(wall_distance(scn.workspace.bounds, xy))) >= scn.safety_radius - 1e-9
        if scn.obstacles:
            assert float(np.min(min_segment_distance(list(scn.obstacles), xy[:-1], xy[1:]))) >= \
                scn.safety_radius - 1e-9
        motions.append(_from_t0(r, dt))
    for i in range(len(motions)):
        assert first_conflict(motions[i], motions[:i] + motions[i + 1:], need - 1e-9) is None, p.robots[i].name
    return motions


# ----------------------------------------------------------------------------- velocity tuning
def _crossing():
    """A path along y = 2 then up to (5, 4), and a robot crossing it downwards at x = 2.5."""
    curve = smoothing.spline_curve(np.array([[0.5, 2.0], [3.0, 2.0], [5.0, 4.0]]))
    t = np.arange(300) * DT
    other = np.column_stack([np.full_like(t, 2.5), 4.0 - 0.15 * t])
    return curve, other[other[:, 1] >= 0.3]


def test_velocity_tuning_stops_mid_path_within_speed_and_acceleration_limits():
    curve, other = _crossing()
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    res = tune(st, [other], 0.36, 1500)
    assert isinstance(res, Tuned)
    still = np.flatnonzero(np.all(np.diff(res.xy, axis=0) == 0, axis=1))
    assert res.waited > 0 and 0 < still[0] and still[-1] < res.arrival - 1, "the wait is mid-path"
    assert first_conflict(res.xy, [other], 0.35) is None
    assert np.allclose(res.xy[0], curve.xy[0]) and np.allclose(res.xy[-1], curve.xy[-1])
    v = np.hypot(*np.diff(res.xy, axis=0).T) / DT
    assert v.max() <= 0.15 + 1e-9 and np.abs(np.diff(v)).max() / DT <= 0.25 + 1e-9
    # alone, the same path is driven without a stop and arrives earlier
    alone = tune(st, [], 0.36, 1500)
    assert alone.waited == 0 and alone.arrival < res.arrival


@pytest.mark.parametrize("seed", [0, 2, 3])
def test_velocity_tuning_free_prefix_and_column_window_change_no_timing(seed):
    # The sweep drives the stretch no other robot comes near at full speed and only searches from just
    # before it; the timing must be the one of the full search from the start (same waits, same arrival).
    rng = np.random.default_rng(seed)
    curve = smoothing.spline_curve(np.array([[0.3, 0.3], [3.0, 0.5], [5.5, 3.0], [5.7, 5.7]]))
    others = []
    for _ in range(3):  # robots crossing the path's upper part from right to left, each after a delay
        y = rng.uniform(1.5, 5.5)
        a, b = np.array([7.5, y]), np.array([2.5, y])
        t = np.linspace(0.0, 1.0, int(np.hypot(*(b - a)) / 0.015) + 1)[:, None]
        others.append(np.vstack([np.repeat(a[None], int(rng.integers(0, 400)), axis=0), a + t * (b - a)]))
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    fast, full = tune(st, others, 0.36, 3000), tune(st, others, 0.36, 3000, prefix=False)
    assert isinstance(fast, Tuned) and isinstance(full, Tuned) and fast.waited > 0
    assert fast.arrival == full.arrival and np.allclose(fast.xy, full.xy)
    assert first_conflict(fast.xy, others, 0.35) is None


def test_velocity_tuning_reports_where_a_parked_robot_blocks_the_path():
    curve, _ = _crossing()
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    parked = np.array([[2.0, 2.0], [2.0, 2.0]])  # parked on the path for ever
    res = tune(st, [parked], 0.36, 1500)
    assert isinstance(res, Blocked) and res.blocker == 0
    assert res.station_xy[0] < 2.0 - 0.3  # stuck before it
    # the sweep ends once its states repeat: the same answer with a horizon ten times longer
    again = tune(st, [parked], 0.36, 15000)
    assert again == res


def test_velocity_tuning_gives_up_only_when_it_cannot_arrive_in_time():
    curve, other = _crossing()
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    best = tune(st, [other], 0.36, 1500)
    assert isinstance(best, Tuned)
    for limit in (best.arrival, best.arrival + 40):  # a timing exists: the very same one
        got = tune(st, [other], 0.36, limit, give_up=True)
        assert isinstance(got, Tuned) and np.array_equal(got.xy, best.xy)
    late = tune(st, [other], 0.36, best.arrival - 1, give_up=True)
    assert isinstance(late, Blocked) and late.sample < best.arrival - 1


def test_velocity_tuning_gives_up_on_a_late_timing_once_it_is_at_full_speed():
    # A detour the coordinator would reject (it must arrive before the best so far: here one sample too
    # late on an open path) is given up as soon as the robot is at full speed, not near the goal: the
    # bound counts the ramp down to rest at the goal (levels - 1 samples a bound of distance / full speed
    # misses), so it is exact once no speed-up is left to make. With the free prefix (driven at full
    # speed before the sweep starts) it is given up at once, more than ``levels`` samples before the goal.
    curve = smoothing.spline_curve(np.array([[0.5, 2.0], [3.0, 2.0], [5.0, 4.0]]))
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    far = np.array([[9.0, 9.0], [9.0, 9.5]])  # another robot, nowhere near the path
    for prefix in (False, True):
        best = tune(st, [far], 0.36, 1500, prefix=prefix)
        assert isinstance(best, Tuned) and best.waited == 0 and st.levels > 2
        late = tune(st, [far], 0.36, best.arrival - 1, prefix=prefix, give_up=True)
        assert isinstance(late, Blocked) and late.sample < best.arrival - st.levels
        if not prefix:
            assert late.sample <= st.levels + 1, "given up while still speeding up"
        got = tune(st, [far], 0.36, best.arrival, prefix=prefix, give_up=True)  # in time: the very same timing
        assert isinstance(got, Tuned) and np.array_equal(got.xy, best.xy)


@pytest.mark.parametrize("speed", [0.15, 0.02])  # six speed levels; one level (every station a coarse one)
def test_station_blocks_find_exactly_the_pairs_the_kd_tree_finds(speed):
    # Blocks taken whole or checked station by station must give the very (point, station) pairs of
    # the k-d tree query they replace, also for points on the circle of radius ``reach`` (to 1 ulp).
    from scipy.spatial import cKDTree
    from mrnav_planner.fleet.station_blocks import StationBlocks

    rng = np.random.default_rng(5)
    curve = smoothing.spline_curve(np.array([[0.5, 0.5], [3.0, 0.8], [3.5, 3.0], [1.0, 2.5]]))
    st = Stations(curve, speed, DT, levels_for(speed, DT, 0.25))
    coarse = st.xy[:: st.stride]
    reach = 0.36 + 0.5 * st.stride * st.ds + 1e-9
    angle = rng.uniform(0.0, 2.0 * np.pi, 3000)
    on_circle = coarse[rng.integers(0, len(coarse), 3000)] + reach * np.column_stack([np.cos(angle), np.sin(angle)])
    points = np.vstack([rng.uniform([0.0, 0.0], [4.0, 3.5], (3000, 2)), on_circle,
                        np.nextafter(on_circle, on_circle + 1.0), np.nextafter(on_circle, on_circle - 1.0)])
    tree = cKDTree(points)
    coarse_pairs = cKDTree(coarse).sparse_distance_matrix(tree, reach, output_type="ndarray")
    want = np.sort(coarse_pairs["j"] * len(coarse) + coarse_pairs["i"])  # a pair as one number
    blocks = StationBlocks(coarse, st.stride * st.ds)
    rows, cols, seg_rows, seg_lo, seg_hi = blocks.near(tree, points, reach)
    length = seg_hi - seg_lo + 1
    seg_cols = np.repeat(seg_lo, length) + np.arange(length.sum()) - np.repeat(np.cumsum(length) - length, length)
    got = np.sort(np.concatenate([rows * len(coarse) + cols, np.repeat(seg_rows, length) * len(coarse) + seg_cols]))
    assert len(seg_rows) and len(rows) and np.array_equal(got, want)  # (also: no pair found twice)


def _earliest_arrival(st, others, distance, horizon):
    """The earliest arrival (samples) of the plain search velocity tuning stands for: boolean (levels, stations)
    reachable sets swept sample by sample over the conflict intervals of ``_conflicts``; None if none."""
    from mrnav_planner.fleet.traffic import Traffic
    from mrnav_planner.fleet.velocity_tuning import _conflicts

    traffic = Traffic(others)
    moving, parked = _conflicts(st, traffic, distance, horizon)
    n, m = len(st), st.levels
    taken = {int(k): np.zeros(n, dtype=bool) for k in moving.samples}
    for s, k in enumerate(moving.samples.tolist()):
        for a, b in zip(*moving.at(s)[:2]):
            taken[k][max(a, 0):b + 1] = True
    goal_last = traffic.last_time_near(st.xy[-1], distance)
    reach = np.zeros((m + 1, n), dtype=bool)
    reach[0, 0] = True
    for k in range(1, horizon):
        free = ~taken.get(k, np.zeros(n, dtype=bool))
        for end, idx, _ in parked:
            if end <= k:
                free[idx] = False
        src = reach.copy()
        src[1:] |= reach[:-1]
        src[:-1] |= reach[1:]
        nxt = np.zeros_like(reach)
        for lv in range(m + 1):
            nxt[lv, lv:] = src[lv, : n - lv] & free[lv:]
        reach = nxt
        if k > goal_last and reach[:2, -1].any():
            return k
    return None


def random_crossers(seed: int) -> tuple:
    """A short curved path and three robots crossing its area on straight lines, each after a random wait (seeded):
    (curve, [(K_j, 2) trajectories every T])."""
    rng = np.random.default_rng(seed)
    curve = smoothing.spline_curve(np.array([[0.3, 0.3], [2.0, 0.5], [3.0, 2.0]]))
    others = []
    for _ in range(3):
        a, b = rng.uniform([0.0, 0.0], [3.5, 2.5]), rng.uniform([0.0, 0.0], [3.5, 2.5])
        t = np.linspace(0.0, 1.0, int(np.hypot(*(b - a)) / 0.015) + 1)[:, None]
        others.append(np.vstack([np.repeat(a[None], int(rng.integers(0, 100)), axis=0), a + t * (b - a)]))
    return curve, others


@pytest.mark.parametrize("seed", [0, 1, 2])  # seed 0: the start is cut off for ever (no timing)
def test_velocity_tuning_arrives_when_a_plain_boolean_search_first_can(seed):
    # The bit-set sweep (levels written out, intervals as int masks) against the same search on boolean
    # arrays: the same earliest arrival, and a timing that only uses free stations, one level at a time.
    curve, others = random_crossers(seed)
    others.append(np.repeat(curve.xy[-1:] + [0.0, 0.5], 2, axis=0))  # parked beside the goal
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    res = tune(st, others, 0.36, 800, prefix=False)
    want = _earliest_arrival(st, others, 0.36, 801)
    assert isinstance(res, Blocked) == (want is None)
    if want is not None:
        assert res.arrival == want and first_conflict(res.xy, others, 0.35) is None


def test_the_shipped_mernn_tracks_a_reference_with_mid_path_stops():
    # The paper references' goals: <= 0.5 cm and <= 0.01 rad clean, wheels within 1 m/s.
    from mrnav_controller.control.controllers import make_controller
    from mrnav_controller.evaluation.tracking import metrics, simulate

    curve, other = _crossing()
    res = tune(Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25)), [other], 0.36, 1500)
    assert res.waited >= 10
    params = RobotParams()
    m = metrics(simulate(res.xy, DT, params, make_controller("mernn", params, sample_time=DT)))
    assert m["max_abs_error_x_m"] <= 0.005 and m["max_abs_error_y_m"] <= 0.005
    assert m["max_abs_error_yaw_rad"] <= 0.01
    assert m["max_abs_wheel_speed_mps"] <= 1.0 and m["saturated_steps"] == 0


# ----------------------------------------------------------------------------- fleets
def test_two_robot_swap_on_one_line():
    scn = load_scenario(CONFIG / "swap_two_robots.yaml")
    p = plan(scn)
    check_fleet(scn, p)
    assert p.robot("robot1").reference.xy[-1].tolist() == list(scn.task("robot2").start)
    assert any("detour" in n or "waits" in n for r in p.robots for n in r.notes)


def _rotation_doc(n: int) -> dict:
    c, radius = 2.5, 1.2
    pts = [[round(c + radius * math.cos(2 * math.pi * i / n), 4), round(c + radius * math.sin(2 * math.pi * i / n), 4)]
           for i in range(n)]
    return {"name": f"rotation-{n}", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 5.0, "ymax": 5.0},
            "robots": [{"name": f"robot{i + 1}", "start": pts[i], "goal": pts[(i + 1) % n]} for i in range(n)]}


def test_rotation_each_robot_to_the_next_ones_start():
    scn = parse_scenario(_rotation_doc(5))
    p = plan(scn)
    check_fleet(scn, p)


def test_eight_robot_circle_swap_around_a_pillar():
    scn = load_scenario(CONFIG / "circle_swap_eight.yaml")
    p = plan(scn)
    check_fleet(scn, p)
    # every robot arrives within 1.6 times the time its own path needs at the nominal speed (+ 2 s ramps)
    for r in p.robots:
        assert r.reference.t[-1] <= 1.6 * (r.length_m / scn.nominal_speed + 2.0), r.name


@pytest.mark.parametrize("seed", [3, 4])
def test_generated_fleets_keep_every_property(seed):
    doc = random_document(seed, size=7.0, robots=6, obstacles=4)
    robots = doc["robots"]
    robots[1]["goal"] = list(robots[0]["start"])  # a queue: robot2 ends where robot1 starts
    scn = parse_scenario(doc)
    check_fleet(scn, plan(scn, seed=seed))


def test_robots_of_their_own_speeds_drive_at_them_and_keep_every_property():
    """A fleet of slow and fast robots (``robots[i].nominal_speed``): each reference cruises at its robot's speed
    (0.1 to 0.4 m/s here), a re-plan of the same robot too, and the coordination keeps every pair apart."""
    doc = random_document(3, size=7.0, robots=6, obstacles=4)
    speeds = [0.1, 0.4, None, 0.25, 0.15, 0.3]
    for r, v in zip(doc["robots"], speeds):
        if v is not None:
            r["nominal_speed"] = v
    scn = parse_scenario(doc)
    p = plan(scn, seed=3)
    check_fleet(scn, p)
    for r, v in zip(p.robots, speeds):
        cruise = float(np.max(np.hypot(*np.diff(r.reference.xy, axis=0).T))) / scn.sample_time
        assert cruise == pytest.approx(v or scn.nominal_speed, rel=0.02), r.name


def _narrow_corridor(tmp_path, bay: bool) -> Path:
    """A 0.6 m wide, 6 m long strip (one robot wide), two robots from opposite ends."""
    obstacles = []
    height = 0.6
    if bay:  # a 1 m x 0.5 m bay above the middle of the strip
        height = 1.1
        obstacles = [{"type": "rectangle", "min": [0.0, 0.6], "max": [2.5, 1.1]},
                     {"type": "rectangle", "min": [3.5, 0.6], "max": [6.0, 1.1]}]
    doc = {"name": "narrow-corridor", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 6.0, "ymax": height},
           "obstacles": obstacles,
           "robots": [{"name": "robot1", "start": [0.4, 0.3], "goal": [5.6, 0.3]},
                      {"name": "robot2", "start": [5.6, 0.3], "goal": [0.4, 0.3]}]}
    path = tmp_path / "corridor.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_corridor_too_narrow_to_pass_exits_3_naming_robots_and_place(tmp_path, capsys):
    path = _narrow_corridor(tmp_path, bay=False)
    assert plan_main(["--scenario", str(path), "--out", str(tmp_path / "o.json")]) == 3
    err = capsys.readouterr().err
    assert "robot1" in err and "robot2" in err, err
    assert "near (" in err and ") m" in err
    # in words: they meet head-on where the way is too narrow for two (0.6 m less 2 x 0.202 m: about 0.19 m)
    assert "the two meet head-on where the way between (" in err and "is too narrow to pass: about 0.1" in err, err
    with pytest.raises(PlanningError) as info:
        plan(load_scenario(path))
    x, y = map(float, str(info.value).split("near (")[1].split(")")[0].split(","))
    assert 0.0 <= x <= 6.0 and 0.0 <= y <= 0.6, "the place lies in the corridor"
    # where and between whom, for the figure: the place the words name, the other robot, both solo paths
    exc = info.value
    first_words = str(exc).split("; nor in two phases")[0]
    assert f"({exc.place[0]:.2f}, {exc.place[1]:.2f}) m" in first_words, (exc.place, first_words)
    assert {exc.robot, exc.blocker} == {"robot1", "robot2"}
    scn = load_scenario(path)
    for task in scn.robots:
        xy = exc.paths[task.name]
        assert xy.shape[1] == 2 and np.allclose(xy[0], task.start) and np.allclose(xy[-1], task.goal)
    back = pickle.loads(pickle.dumps(exc))  # as it comes back from a worker process
    assert (type(back), back.robot, back.reason, back.place, back.blocker) == \
        (type(exc), exc.robot, exc.reason, exc.place, exc.blocker)
    assert all(np.array_equal(back.paths[k], v) for k, v in exc.paths.items())
    report = json.loads(json.dumps(exc.report()))  # as the planner node writes it for bringup's figure
    assert (report["robot"], report["blocker"], report["headline"]) == (exc.robot, exc.blocker, exc.headline())
    assert report["place"] == pytest.approx(list(exc.place), abs=1e-4) and report["timeout"] is False
    assert np.allclose(report["paths"][exc.robot], exc.paths[exc.robot], atol=1e-4)
    # and the plan command draws it where a figure was asked for (no plan written, the figure's folder kept)
    fig = tmp_path / "figs" / "failed.png"
    assert plan_main([str(path), "--out", str(tmp_path / "none" / "o.json"), "--fleet-plot", str(fig)]) == 3
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not (tmp_path / "none").exists()
    assert f"wrote {fig} (where the plan failed)" in capsys.readouterr().out


def test_a_narrow_meeting_is_named_only_head_on_in_a_way_too_narrow_for_two():
    from mrnav_planner.fleet.head_on import narrow_meeting, widths
    from mrnav_planner.path.clearance import SafeModel

    def model(height):  # a 6 m strip, inflated as the planner's (0.202 m)
        return SafeModel.build((0.0, 0.0, 6.0, height), [], 0.202)

    x = np.linspace(0.4, 5.6, 300)
    east = np.column_stack([x, np.full_like(x, 0.3)])
    west = east[::-1].copy()
    assert widths(model(0.6), east[:3], np.zeros(3)) == pytest.approx(0.6 - 2 * 0.202, abs=0.021)
    said = narrow_meeting(east, west, model(0.6), 0.35)
    assert said is not None and "too narrow to pass" in said and "0.35 m (2 radii + clearance)" in said
    assert narrow_meeting(east, east.copy(), model(0.6), 0.35) is None  # the same way round: a queue, not head-on
    wide = np.column_stack([x, np.full_like(x, 0.6)])
    assert narrow_meeting(wide, wide[::-1].copy(), model(1.2), 0.35) is None  # 1.2 m: room for two side by side
    far = np.column_stack([x, np.full_like(x, 1.0)])
    assert narrow_meeting(east, far[::-1].copy(), model(1.2), 0.35) is None  # paths 0.7 m apart never meet


def test_a_queue_that_must_change_order_in_a_narrow_way_is_named_so():
    from mrnav_planner.fleet.head_on import narrow_overtaking
    from mrnav_planner.path.clearance import SafeModel

    strip = SafeModel.build((0.0, 0.0, 6.0, 0.6), [], 0.202)  # 0.6 m wide: one robot

    def east(x0, x1):
        return np.column_stack([np.linspace(x0, x1, 200), np.full(200, 0.3)])

    # the robot behind (from 0.4 m) goes beyond the one ahead (from 1.4 m to 4.0 m): one must overtake
    said = narrow_overtaking(east(0.4, 5.6), east(1.4, 4.0), strip, 0.35)
    assert said is not None and said.startswith("the two follow one another along the way between (") and \
        "must change order along it" in said and "nowhere along it lets one wait aside" in said, said
    other = narrow_overtaking(east(1.4, 4.0), east(0.4, 5.6), strip, 0.35)  # the other robot named first
    assert other is not None and "must change order along it" in other, other
    # a queue that keeps its order (the one ahead goes further), head-on robots, a way wide enough: none
    assert narrow_overtaking(east(0.4, 4.0), east(1.4, 5.6), strip, 0.35) is None
    assert narrow_overtaking(east(0.4, 5.6), east(5.6, 0.4), strip, 0.35) is None
    wide = SafeModel.build((0.0, 0.0, 6.0, 1.2), [], 0.202)
    assert narrow_overtaking(east(0.4, 5.6), east(1.4, 4.0), wide, 0.35) is None


def test_the_same_corridor_with_a_bay_is_solved_by_stepping_into_it(tmp_path):
    scn = load_scenario(_narrow_corridor(tmp_path, bay=True))
    p = plan(scn)
    motions = check_fleet(scn, p)
    in_bay = [np.any(m[:, 1] > 0.6) for m in motions]
    assert any(in_bay), "one robot uses the bay"


def test_place_one_against_fixed_trajectories_and_a_stopped_robot():
    # The live re-planning entry point: one robot, from a time offset, against others' timed plans.
    from mrnav_planner.fleet.coordination import Placed, Settings, option_of, place_one
    from mrnav_planner.path.timing import time_curve

    curve, other = _crossing()
    solo = time_curve(curve, DT, 0.15, RobotParams())
    cfg = Settings(distance=0.35, dt=DT, max_acceleration=0.25, max_wait=60.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=0)
    lead = np.vstack([np.repeat(other[:1], 50, axis=0), other])  # the crosser, 5 s late from t = 0
    got = place_one(option_of(solo.xy, solo.yaw, solo.speed), [lead], np.array([[4.8, 0.5]]), cfg, offset=50)
    assert isinstance(got, Placed) and got.waited > 0
    assert np.allclose(got.xy[0], solo.xy[0]) and np.allclose(got.xy[-1], solo.xy[-1])
    assert first_conflict(got.xy, [lead[50:], np.array([[4.8, 0.5]])], 0.35) is None
    # a stopped robot on the goal: blocked, and it says so
    blocked = place_one(option_of(solo.xy, solo.yaw, solo.speed), [], np.array([solo.xy[-1] + 0.1]), cfg)
    assert isinstance(blocked, Blocked) and blocked.blocker == 0


def test_a_slow_down_along_a_curve_turns_smoothly_on_the_spline_through_the_reference():
    # A robot on an arc waits for a crosser. Tuned along its solo reference's polyline (vertices 25 mm apart), its
    # slower samples turn nowhere inside a chord and by a whole vertex's angle across one: the wheel speeds step.
    # Along the spline through the vertices (the coordinator's ``smooth``) they change by about one speed level a
    # sample on the arc, a * T (1 + l / (2 R)); the same arrival, clear of the crosser.
    from mrnav_planner.fleet.coordination import Coordinator, Placed, Settings, option_of
    from mrnav_planner.path.timing import time_curve

    robot, radius = RobotParams(), 0.6
    th = np.linspace(-np.pi / 2, np.pi / 2, 400)
    arc = smoothing.polyline_curve(np.column_stack([2 + radius * np.cos(th), 2 + radius * np.sin(th)]))
    solo = time_curve(arc, DT, 0.25, robot)
    option = option_of(solo.xy, solo.yaw, solo.speed)
    k_mid = int(np.argmin(np.abs(solo.xy[:, 1] - 2.0)))  # alone, it is at the arc's middle (2.6, 2) then
    x = 2 + radius + 0.25 * DT * (k_mid - np.arange(k_mid + 200))  # the crosser is there at that very sample
    crosser = np.column_stack([x, np.full(len(x), 2.0)])
    cfg = Settings(distance=0.35, dt=DT, max_acceleration=0.25, max_wait=60.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=0)
    bound = 0.25 * DT * (1 + robot.wheel_base / (2 * radius)) * 1.2
    steps, arrivals = {}, {}
    for name, smooth in (("polyline", None), ("spline", lambda o: smoothing.vertex_spline(o.curve))):
        got = Coordinator([option], lambda i, via, discs, search=True: (None, False), cfg, smooth=smooth).place(
            0, [crosser], crosser[-1:])
        assert isinstance(got, Placed) and got.waited > 0
        assert np.array_equal(got.xy[0], solo.xy[0]) and np.array_equal(got.xy[-1], solo.xy[-1])
        assert first_conflict(got.xy, [crosser], 0.35) is None
        v = np.hypot(*np.diff(got.xy, axis=0).T) / DT
        assert v.max() <= 0.25 * (1 + 1e-6) and np.abs(np.diff(v)).max() <= 0.25 * DT * 1.001
        _, wheels = reference_wheel_speeds(got.xy, DT, robot, initial_yaw=float(got.yaw[0]))
        steps[name], arrivals[name] = float(np.abs(np.diff(wheels, axis=0)).max()), len(got.xy) - 1
    assert arrivals["spline"] == arrivals["polyline"]
    assert steps["spline"] <= bound < steps["polyline"], steps


def test_open_circle_swap_streams_round_a_roundabout_instead_of_queueing():
    from mrnav_planner.fleet.roundabout import find_hub, ring_radius, ring_vias

    n, radius, c = 8, 1.5, 2.2
    pts = [(c + radius * math.cos(2 * math.pi * i / n), c + radius * math.sin(2 * math.pi * i / n)) for i in range(n)]
    lines = [np.linspace(pts[i], pts[(i + n // 2) % n], 200) for i in range(n)]
    hub = find_hub(lines, 0.35)
    assert hub is not None and len(hub.robots) == n and np.allclose(hub.centre, [c, c], atol=0.01)
    r = ring_radius(0.35, n)
    assert 2 * r * math.sin(math.pi / n) >= 0.35
    vias = ring_vias(np.array(pts[0]), np.array(pts[n // 2]), hub, r)
    assert np.allclose(np.hypot(*(vias - hub.centre).T), r)
    assert np.all(np.diff(np.unwrap(np.arctan2(*(vias - hub.centre).T[::-1]))) > 0), "counter-clockwise"
    doc = {"name": "open-circle", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 4.4, "ymax": 4.4},
           "robots": [{"name": f"robot{i + 1}", "start": [round(p[0], 4), round(p[1], 4)],
                       "goal": [round(2 * c - p[0], 4), round(2 * c - p[1], 4)]} for i, p in enumerate(pts)]}
    scn = parse_scenario(doc)
    p = plan(scn)
    check_fleet(scn, p)
    # the note counts the robots that drive on the ring in the final plan (later passes may take some off it)
    on_ring = [r.name for r in p.robots if any(n.startswith("roundabout round (") for n in r.notes)]
    said = [n for n in p.notes if "(a roundabout)" in n]
    assert on_ring and said == [f"{len(on_ring)} of the {n} robots whose straight lines cross at (2.20, 2.20) pass it "
                                f"on the right, on a ring of radius {r:.2f} m or wider (a roundabout), instead of "
                                f"queueing through it"], (said, on_ring)
    alone = 2 * radius / scn.nominal_speed + 2.0  # the diameter at the nominal speed, plus the two ramps
    assert max(r.reference.t[-1] for r in p.robots) <= 1.3 * alone


def test_robots_meeting_head_on_in_a_corridor_keep_right_and_pass_without_waiting(tmp_path):
    from mrnav_planner.fleet.lanes import right_lane

    line = np.column_stack([np.linspace(0.0, 4.0, 41), np.full(41, 1.0)])  # eastwards along y = 1
    lane = right_lane(line, 0.2, taper=0.7)
    assert np.allclose(lane[:, 1], 0.8) and lane[0, 0] == pytest.approx(0.7) and lane[-1, 0] == pytest.approx(3.3)
    # a 1 m wide, 6 m long corridor between two rooms (bench/fleet_scenes.py's), no bay
    doc = {"name": "corridor", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 9.0, "ymax": 4.0},
           "obstacles": [{"type": "rectangle", "min": [1.5, 0.0], "max": [7.5, 1.5]},
                         {"type": "rectangle", "min": [1.5, 2.5], "max": [7.5, 4.0]}],
           "robots": [{"name": "robot1", "start": [0.6, 2.0], "goal": [8.4, 2.0]},
                      {"name": "robot2", "start": [8.4, 2.0], "goal": [0.6, 2.0]}]}
    scn = parse_scenario(doc)
    p = plan(scn)
    motions = check_fleet(scn, p)
    assert any("keep" in note and "right" in note for note in p.notes)
    alone = 7.8 / scn.nominal_speed + 2.0
    assert max(r.reference.t[-1] for r in p.robots) <= 1.1 * alone, "they pass, nobody waits for the other"
    assert motions[0][len(motions[0]) // 2, 1] < 2.0 < motions[1][len(motions[1]) // 2, 1], "each on its right"


def test_a_bounded_run_stops_once_it_cannot_beat_the_plan_in_hand_and_traffic_gives_the_same_timing():
    # Two robots crossing: the run with no bound, with a bound it beats, and with one it cannot beat.
    from mrnav_planner.fleet.coordination import CoordinationError, Coordinator, Settings, option_of
    from mrnav_planner.fleet.traffic import Traffic
    from mrnav_planner.path.timing import time_curve

    curve, other = _crossing()
    solo = time_curve(curve, DT, 0.15, RobotParams())
    crosser = time_curve(smoothing.polyline_curve(other[[0, -1]]), DT, 0.15, RobotParams())
    first = [option_of(solo.xy, solo.yaw, solo.speed), option_of(crosser.xy, crosser.yaw, crosser.speed)]
    cfg = Settings(distance=0.35, dt=DT, max_acceleration=0.25, max_wait=60.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=1)
    coord = Coordinator(first, lambda i, via, discs, search=True: (None, False), cfg)
    placed, _order, _ = coord.run([1, 0])
    cost = (max(len(p.xy) for p in placed) - 1, sum(len(p.xy) - 1 for p in placed))
    assert len(placed[0].xy) > len(solo.xy), "robot 0 gives way: the plan costs more than the solo bound"
    again, _, _ = coord.run([1, 0], bound=(cost[0], cost[1] + 1))  # beatable by the same plan: kept
    assert all(np.array_equal(a.xy, b.xy) for a, b in zip(placed, again))
    with pytest.raises(CoordinationError, match="cannot beat"):
        coord.run([1, 0], bound=(len(crosser.xy) - 1, len(crosser.xy) + len(solo.xy) - 2))  # the solo bound
    # velocity tuning against a Traffic index gives the very timing it gives against the list
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    moving = [other, other[::-1].copy(), np.repeat(other[:1], 30, axis=0)]
    a, b = tune(st, moving, 0.36, 1500), tune(st, Traffic(moving), 0.36, 1500)
    assert isinstance(a, Tuned) and a.waited > 0 and np.array_equal(a.xy, b.xy)


def _covered(moving, n: int) -> dict:
    """Per sample, the set of stations the conflict intervals of ``_conflicts`` block (bool (n,) arrays)."""
    out = {}
    for s, k in enumerate(moving.samples.tolist()):
        lo, hi, _who = moving.at(s)
        mask = np.zeros(n, dtype=bool)
        for a, b in zip(lo, hi):
            mask[a:b + 1] = True
        out[k] = mask
    return out


def test_conflict_intervals_are_the_same_with_waits_stored_once_and_cover_every_close_station():
    # Traffic stores a wait (equal consecutive samples) once; the conflict intervals must be those of
    # the same robots with every sample stored (the waits nudged by 1e-12 m), and cover every
    # station truly closer than the distance at every sample. The path loops back past its start, so
    # some points meet it twice (two intervals).
    from mrnav_planner.fleet.traffic import Traffic
    from mrnav_planner.fleet.velocity_tuning import _conflicts

    rng = np.random.default_rng(4)
    curve = smoothing.polyline_curve(np.array([[0.5, 0.5], [4.0, 0.5], [4.0, 1.4], [0.5, 1.4]]))
    st = Stations(curve, 0.15, DT, levels_for(0.15, DT, 0.25))
    others = []
    for _ in range(4):
        a, b = rng.uniform([0.0, 0.0], [4.5, 2.0]), rng.uniform([0.0, 0.0], [4.5, 2.0])
        t = np.linspace(0.0, 1.0, int(np.hypot(*(b - a)) / 0.015) + 2)[:, None]
        leg = a + t * (b - a)
        k = int(rng.integers(5, len(leg) - 5))  # waits at its start and in the middle
        others.append(np.vstack([np.repeat(a[None], int(rng.integers(1, 60)), axis=0), leg[:k],
                                 np.repeat(leg[k:k + 1], int(rng.integers(2, 80)), axis=0), leg[k:]]))
    jitter = [o + rng.normal(0.0, 1e-12, o.shape) for o in others]
    packed, full = Traffic(others), Traffic(jitter)
    assert len(packed.points) < len(full.points) == sum(len(o) - 1 for o in others)
    horizon = 900
    m_packed, _ = _conflicts(st, packed, 0.36, horizon)
    m_full, _ = _conflicts(st, full, 0.36, horizon)
    a, b = _covered(m_packed, len(st)), _covered(m_full, len(st))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert any(len(v[0]) > len(set(v[2].tolist())) for v in map(m_packed.at, range(len(m_packed)))), \
        "no point met the path twice"
    for j, o in enumerate(others):
        for k in range(min(len(o) - 1, horizon)):
            close = np.flatnonzero(np.hypot(*(st.xy - o[k]).T) < 0.36)
            assert len(close) == 0 or (k in a and a[k][close].all()), (j, k)
    assert packed.last_time_near(others[0][0], 0.01) == full.last_time_near(others[0][0], 0.01)


def test_first_conflict_in_batches_matches_the_pair_by_pair_check(monkeypatch):
    import mrnav_planner.fleet.coordination as coordination
    from mrnav_sim.model.geometry import point_segment_distance

    def pairwise(xy, others, distance):  # the plain definition: every pair, padded with its parked end
        best = None
        for t in others:
            h = max(len(xy), len(t)) + 1
            rel = xy[np.minimum(np.arange(h), len(xy) - 1)] - t[np.minimum(np.arange(h), len(t) - 1)]
            bad = np.flatnonzero(point_segment_distance(np.zeros_like(rel[:-1]), rel[:-1], rel[1:]) < distance)
            if len(bad) and (best is None or bad[0] < best):
                best = int(bad[0])
        return best

    from mrnav_planner.fleet import separation

    rng = np.random.default_rng(7)
    found = 0
    for trial in range(30):
        trajs = [np.cumsum(rng.normal(0.0, 0.02, (int(rng.integers(1, 300)), 2)), axis=0) + rng.uniform(0, 3, 2)
                 for _ in range(6)]
        if trial % 3 == 0:  # waits: repeated samples
            trajs = [np.repeat(t, rng.integers(1, 4, len(t)), axis=0) for t in trajs]
        want = pairwise(trajs[0], trajs[1:], 0.35)
        found += want is not None
        # time windows of one interval, a few, the default; one window a batch, a few, all at once
        for window, batch in ((1, 1), (3, 10), (separation.WINDOW, 1), (separation.WINDOW, 200_000)):
            monkeypatch.setattr(separation, "WINDOW", window)
            monkeypatch.setattr(separation, "BATCH", batch)
            assert coordination.first_conflict(trajs[0], trajs[1:], 0.35) == want, (trial, window, batch)
    assert 5 < found < 30  # both answers occur


def test_first_conflict_keeps_the_window_boxes_of_the_arrays_it_is_given():
    # Trajectories that came back from a forked search are unpickled arrays, for which np.asarray makes a new
    # view at every call: the boxes must be kept for the arrays themselves, not for such views.
    import pickle
    from mrnav_planner.fleet import separation
    from mrnav_planner.fleet.traffic import Traffic

    trajs = pickle.loads(pickle.dumps([np.cumsum(np.full((100, 2), 0.01), axis=0) + [0.0, 0.2 * i] for i in range(3)]))
    assert first_conflict(trajs[0], trajs[1:], 0.35) == 0
    assert all(separation._boxes[id(t)][0]() is t for t in trajs)
    assert all(a is b for a, b in zip(Traffic(trajs).trajectories, trajs))


@pytest.mark.parametrize("seed", [2, 8, 16, 18])
def test_remembered_placements_give_the_very_plan_placing_afresh_gives(seed, monkeypatch):
    # Small rooms with priority changes and second priority orders: each plan, made with the placements
    # kept across attempts and orders, is the plan made by placing every robot afresh, sample for sample.
    from mrnav_planner.fleet import coordinator_setup
    from mrnav_planner.fleet.coordination import Coordinator

    scn = parse_scenario(random_document(seed, size=6.0, robots=10, obstacles=4))
    made = []
    init = coordinator_setup.TurningCoordinator.__init__

    def spy(self, *args, **kwargs):
        init(self, *args, **kwargs)
        made.append(self)

    monkeypatch.setattr(coordinator_setup.TurningCoordinator, "__init__", spy)
    kept = plan(scn, seed=seed)
    check_fleet(scn, kept)
    assert sum(c.reused for c in made) > 0, "no placement was kept: the test shows nothing"
    monkeypatch.setattr(Coordinator, "_reuse", lambda self, i, ahead: None)
    fresh = plan(scn, seed=seed)
    assert kept.notes == fresh.notes
    for a, b in zip(kept.robots, fresh.robots):
        assert np.array_equal(a.reference.t, b.reference.t) and np.array_equal(a.reference.xy, b.reference.xy), a.name


def test_a_remembered_placement_is_kept_only_when_the_robots_ahead_cannot_change_it():
    # Robot 0 waits for robot 1 crossing its path. Ahead of it again with a robot far away added, it keeps
    # that placement; with a robot passing near its path it is placed afresh, and with robot 1 gone too
    # (it need not wait); that first choice at its solo timing is kept while robots ahead keep clear of it.
    from mrnav_planner.fleet.coordination import Coordinator, Settings, option_of
    from mrnav_planner.path.timing import time_curve

    curve, other = _crossing()
    solo = time_curve(curve, DT, 0.15, RobotParams())
    crosser = time_curve(smoothing.polyline_curve(other[[0, -1]]), DT, 0.15, RobotParams())
    y = np.linspace(4.0, 0.5, 240)
    far, near = np.column_stack([np.full(240, 8.0), y]), np.column_stack([np.full(240, 4.0), y])
    first = [option_of(solo.xy, solo.yaw, solo.speed), option_of(crosser.xy, crosser.yaw, crosser.speed),
             option_of(far, np.full(240, -math.pi / 2), 0.15), option_of(near, np.full(240, -math.pi / 2), 0.15)]
    cfg = Settings(distance=0.35, dt=DT, max_acceleration=0.25, max_wait=60.0, detour_gain=1.0,
                   detour_offsets=(0.4,), max_reorders=0)
    coord = Coordinator(first, lambda i, via, discs, search=True: (None, False), cfg)
    placed, _, _ = coord.run([1, 0, 2, 3])
    assert placed[0].waited > 0 and placed[0].xy is not first[0].solo_xy
    assert coord.run([2, 1, 0, 3])[0][0] is placed[0]
    near_ahead = coord.run([3, 1, 0, 2])[0][0]
    assert near_ahead is not placed[0] and first_conflict(near_ahead.xy, [near, crosser.xy], 0.35) is None
    alone = coord.run([0, 1, 2, 3])[0][0]
    assert alone.xy is first[0].solo_xy
    assert coord.run([2, 0, 1, 3])[0][0] is alone
    assert coord.run([1, 0, 2, 3])[0][0] is placed[0]  # the first placement is remembered still


def test_more_priority_orders_with_the_longest_waiter_first_beat_the_first_plan_and_keep_every_property():
    # A 10-robot room whose first plans' sum of arrival times is above 1.15 x the solo durations: moving
    # the robot that waited longest to the front gives a plan that arrives earlier (and is checked whole).
    scn = parse_scenario(random_document(24, size=6.0, robots=10, obstacles=4))
    # (without the neighbourhood search, which runs before the extra orders and may leave them nothing to do)
    plain = plan(scn, seed=24, config=PlannerConfig(order_rounds=0, neighbourhood_rounds=0))
    better = plan(scn, seed=24, config=PlannerConfig(neighbourhood_rounds=0))
    check_fleet(scn, better)

    def cost(p):
        return max(r.reference.t[-1] for r in p.robots), sum(r.reference.t[-1] for r in p.robots)

    assert cost(better) < cost(plain) and any("waited longest" in n for n in better.notes)
    assert not any("waited longest" in n for n in plain.notes)
    with pytest.raises(ValueError, match="order_rounds"):
        PlannerConfig(order_rounds=-1)
