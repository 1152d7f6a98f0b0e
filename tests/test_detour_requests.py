"""The coordinator's detour requests: cheap rejects that give the answers of the full computation."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import coordination
from mrnav_planner.fleet.coordination import Coordinator, Settings, _no_detour, first_conflict, option_of, \
    parked_across
from mrnav_planner.planner import PlanningError, plan
from mrnav_planner.randmaps import random_document
from mrnav_planner.fleet.traffic import Traffic
from mrnav_planner.fleet.velocity_tuning import Blocked, Stations, Tuned, levels_for, tune
from mrnav_planner.path import smoothing

DT, SPEED, ACC, DIST = 0.1, 0.3, 0.25, 0.36
ROOM = dict(seed=1, size=10.0, robots=20, obstacles=8)  # a room whose coordination skips detour tunings (asserted)


def _arriving(goal, frm, samples: int) -> np.ndarray:
    """A robot driving straight from ``frm`` to ``goal`` in ``samples`` samples, parked there after."""
    f = np.linspace(0.0, 1.0, samples + 1)[:, None]
    return (1.0 - f) * np.asarray(frm, float) + f * np.asarray(goal, float)


def test_a_robot_parked_across_the_path_before_it_can_pass_bars_it_and_one_parking_later_does_not():
    # densified, like the sampled references the coordinator's detours are (a sparse polyline is never rejected)
    corners = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.5]])
    assert parked_across(smoothing.polyline_curve(corners), SPEED, DT, Traffic([corners[1:2]]), DIST) == -1
    curve = smoothing.polyline_curve(smoothing.densify(corners, 0.03))
    st = Stations(curve, SPEED, DT, levels_for(SPEED, DT, ACC))
    # parks on the path at (2, 0.1) after 20 samples: the robot needs more than 60 at full speed to get there
    early = Traffic([_arriving((2.0, 0.1), (2.0, 3.0), 20)])
    assert parked_across(curve, SPEED, DT, early, DIST) == 0
    assert isinstance(tune(st, early, DIST, 4000), Blocked)
    # parks there only after 400 samples: the robot passes long before, so no reject and a timing exists
    late = Traffic([_arriving((2.0, 0.1), (2.0, 3.0), 400)])
    assert parked_across(curve, SPEED, DT, late, DIST) == -1
    assert isinstance(tune(st, late, DIST, 4000), Tuned)
    # parked beside the path, farther than the distance: no reject
    beside = Traffic([_arriving((2.0, 0.5), (2.0, 3.0), 5)])
    assert parked_across(curve, SPEED, DT, beside, DIST) == -1


@pytest.mark.parametrize("seed", range(3))
def test_whenever_a_parked_robot_bars_the_path_the_velocity_tuning_finds_no_timing(seed):
    """On random paths among random robots (most parking on or near the path at random times): every
    reject is a path whose tuning, with or without giving up, ends blocked; and both kinds occur."""
    rng = np.random.default_rng(seed)
    rejected = timed = 0
    for _ in range(40):
        pts = np.cumsum(rng.uniform(-1.0, 1.0, (4, 2)) + [1.2, 0.0], axis=0)
        curve = smoothing.polyline_curve(smoothing.densify(pts, float(rng.uniform(0.01, 0.06))))
        st = Stations(curve, SPEED, DT, levels_for(SPEED, DT, ACC))
        others = []
        for _ in range(rng.integers(1, 4)):
            goal = curve.position(rng.uniform(0.1, 0.9, 1) * curve.length)[0] + rng.normal(0.0, 0.2, 2)
            others.append(_arriving(goal, goal + rng.uniform(-3.0, 3.0, 2), int(rng.integers(1, 250))))
        traffic = Traffic(others)
        barred = parked_across(curve, SPEED, DT, traffic, DIST)
        full = tune(st, traffic, DIST, 3000)
        if barred >= 0:
            rejected += 1
            assert isinstance(full, Blocked)
            assert isinstance(tune(st, traffic, DIST, 3000, give_up=True), Blocked)
            assert np.hypot(*(others[barred][-1] - curve.xy).T).min() < DIST
        timed += isinstance(full, Tuned)
    assert rejected >= 3 and timed >= 3


def test_the_near_robots_give_first_conflict_its_very_answer():
    """Coordinator._near (from cached boxes) keeps exactly the trajectories first_conflict would look at."""
    rng = np.random.default_rng(7)
    coord = Coordinator([option_of(np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros(2), SPEED)], _no_detour,
                        Settings(distance=DIST, dt=DT, max_acceleration=ACC, max_wait=60.0, detour_gain=1.0,
                                 detour_offsets=(0.4,), max_reorders=0))
    for _ in range(30):
        others = [np.cumsum(rng.normal(0.0, 0.05, (int(rng.integers(1, 200)), 2)), axis=0) + rng.uniform(-3, 3, 2)
                  for _ in range(8)]
        xy = np.cumsum(rng.normal(0.02, 0.05, (150, 2)), axis=0) + rng.uniform(-2, 2, 2)
        near = coord._near(xy, others, coord._boxes_of(others))
        assert first_conflict(xy, near, DIST) == first_conflict(xy, others, DIST)
        assert all(any(t is o for o in others) for t in near) and len(near) <= len(others)


def test_a_room_plans_the_same_with_the_parked_robot_rejects_as_without_them(monkeypatch):
    """The rejects change no answer: a room whose coordination skips detour tunings is planned again with
    the reject switched off, and every robot's reference is the same, sample for sample."""
    scn = parse_scenario(random_document(**ROOM))
    skipped = []
    real_place = Coordinator.place

    def counting_place(self, *args):
        before = self.parked_skips
        got = real_place(self, *args)
        skipped.append(self.parked_skips - before)
        return got

    monkeypatch.setattr(Coordinator, "place", counting_place)
    serial = PlannerConfig(search_workers=1)  # every placement in this process, where the count is kept
    with_rejects = plan(scn, config=serial)
    assert sum(skipped) > 0
    monkeypatch.setattr(coordination, "parked_across", lambda *args: -1)
    without = plan(scn, config=serial)
    for a, b in zip(with_rejects.robots, without.robots):
        for field in ("t", "x", "y", "yaw"):
            assert np.array_equal(getattr(a.reference, field), getattr(b.reference, field)), (a.name, field)


def test_a_robot_that_would_arrive_late_gets_searched_detours_only_with_search_late():
    """``Settings.search_late``: quarter-orbit detour legs (here: the only way round) are searched for a robot
    whose best timing arrives more than that late, not only for one with no timing at all."""
    from mrnav_sim.model.kinematics import RobotParams
    from mrnav_planner.path.timing import time_curve

    def timed(points):
        t = time_curve(smoothing.spline_curve(np.array(points, float), 0.25), DT, 0.15, RobotParams())
        return option_of(t.xy, t.yaw, t.speed)

    first = timed([[0.0, 0.0], [6.0, 0.0]])
    around = timed([[0.0, 0.0], [3.0, 1.2], [6.0, 0.0]])
    around.label = "detour via (3.00, 1.20)"
    # another robot crawls across the path at x = 3 (0.02 m/s) and keeps the crossing until about 43 s
    k = np.arange(2000)
    crosser = np.column_stack([np.full(len(k), 3.0), -0.5 + 0.002 * k])
    asked = []

    def builder(i, via, discs, search=True):  # straight legs never get round; a searched leg does
        asked.append(bool(search))
        return (around, True) if search else (None, False)

    results = {}
    for late in (0.0, 5.0):
        asked.clear()
        settings = Settings(distance=DIST, dt=DT, max_acceleration=ACC, max_wait=120.0, detour_gain=1.0,
                            detour_offsets=(0.4, 0.8), max_reorders=0, search_late=late)
        got = Coordinator([first], builder, settings).place(0, [crosser], np.zeros((0, 2)))
        assert isinstance(got, coordination.Placed)
        assert first_conflict(got.xy, [crosser], DIST) is None
        results[late] = (got, list(asked))
    plain, plain_asked = results[0.0]
    deep, deep_asked = results[5.0]
    assert plain.option is first and plain.waited * DT > 15.0  # it waits for the crawler
    assert not any(plain_asked)  # (it has a timing: nothing searched)
    assert deep.option.label.startswith("detour") and any(deep_asked)
    assert len(deep.xy) < len(plain.xy) - 10 / DT  # more than 10 s earlier


def test_a_fleet_the_first_attempt_cannot_place_is_placed_again(monkeypatch):
    """The planner's further attempts: only after a failed first one, with ``search_late`` in the settings, then
    also ``keep_starts_clear``, then ``avoid_later_starts`` (revised prioritised planning) with more priority changes,
    then (with the first settings) every robot keeping right; none after a timeout (``coordination_time_limit``),
    only the last with ``search_late: 0``; where none places it, the first reason is reported."""
    from pathlib import Path

    from mrnav_sim.model.scenario import load_scenario
    from mrnav_planner.fleet import space_time

    scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / "swap_two_robots.yaml")
    real = space_time.attempt
    seen = []
    late = PlannerConfig().search_late

    def failing(fails, error=coordination.CoordinationError):
        def run(scn_, cfg, first, settings, *rest):
            seen.append((settings.search_late, settings.keep_starts_clear, settings.avoid_later_starts))
            if len(seen) <= fails:
                raise error(1, 0, (1.0, 2.0), "made up for the test")
            return real(scn_, cfg, first, settings, *rest)
        return run

    monkeypatch.setattr(space_time, "attempt", failing(1))
    p = plan(scn)
    assert seen == [(0.0, False, False), (late, False, False)]
    assert any("placed on attempt 2" in n for n in p.notes)
    seen.clear()
    monkeypatch.setattr(space_time, "attempt", failing(2))
    p = plan(scn)
    assert seen == [(0.0, False, False), (late, False, False), (late, True, False)]
    assert any("placed on attempt 3" in n and "starts" in n for n in p.notes)
    seen.clear()
    monkeypatch.setattr(space_time, "attempt", failing(3))
    p = plan(scn)
    assert seen == [(0.0, False, False), (late, False, False), (late, True, False), (late, False, True)]
    assert any("placed on attempt 4" in n and "revised prioritised planning" in n for n in p.notes)
    seen.clear()
    monkeypatch.setattr(space_time, "attempt", failing(4))
    p = plan(scn)  # the fifth starts from every robot keeping right, with the first attempt's settings
    assert seen[4:] == [(0.0, False, False)] and len(seen) == 5
    assert any("placed keeping right after 4 attempt(s)" in n for n in p.notes), p.notes
    seen.clear()
    monkeypatch.setattr(space_time, "attempt", failing(5))
    no_phases = PlannerConfig(step_aside=False)  # (the two robots start at each other's goals: see test_step_aside)
    with pytest.raises(PlanningError, match="made up for the test"):
        plan(scn, config=no_phases)
    assert len(seen) == 5
    seen.clear()
    with pytest.raises(PlanningError, match="made up for the test"):
        plan(scn, config=dataclasses.replace(no_phases, search_late=0.0))
    assert seen == [(0.0, False, False)] * 2  # the first attempt and keeping right
    seen.clear()
    # after the five, the swap is planned in two phases (each a fleet plan: the attempts that follow)
    p = plan(scn)
    assert len(seen) == 7 and any("placed in two phases" in n for n in p.notes), (seen, p.notes)
    seen.clear()
    monkeypatch.setattr(space_time, "attempt", failing(1, coordination.CoordinationTimeout))
    with pytest.raises(PlanningError, match="made up for the test"):
        plan(scn)
    assert seen == [(0.0, False, False)]


def test_robots_on_each_others_paths_from_their_starts_are_placed_when_one_keeps_clear_of_the_others_start(monkeypatch):
    """A generated 12-robot room (7 m, seed 78) where robots start on each other's paths: placing either first
    blocks the other at its start, so priority changes alone fail (exit 3); with the robot placed first keeping
    clear of the other's start (the planner's third attempt) the fleet is placed, every pair apart at every
    instant and every robot from its start to its goal. (Seed 14's room was such a room until detours through a
    tight corner were driven slower there alone instead of slower all along: its first attempt places it now.)"""
    from test_fleet_coordination import check_fleet
    from mrnav_planner.fleet import space_time

    scn = parse_scenario(random_document(78, size=7.0, robots=12, obstacles=6))

    monkeypatch.setattr(space_time, "FALLBACK_REORDERS", None)  # (every robot keeping right places it too)
    with pytest.raises(PlanningError):  # (step_aside off: moving one robot at a time places it too, much slower)
        plan(scn, seed=78, config=PlannerConfig(search_late=0.0, step_aside=False))
    monkeypatch.undo()
    p = plan(scn, seed=78)
    assert any("placed on attempt 3" in n for n in p.notes)
    assert any("kept clear of the starts" in n for n in p.notes)
    check_fleet(scn, p)


def test_a_robot_keeping_clear_of_another_start_leaves_it_room_to_wait_there():
    """A generated 25-robot room (10 m, 12 obstacles, seed 21) where robot9 and robot7 start on each other's paths:
    the third attempt used to keep the start clear at exactly the distance, so the robot placed first skimmed it and
    the robot starting there, tuned with the tuning's margin, could not even wait at its start (exit 3). Kept clear
    by a ring of points round it (``Coordinator._kept_clear``) the fleet is placed on that attempt."""
    import sys
    from pathlib import Path

    from test_fleet_coordination import check_fleet

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import fleet_scenes

    scn = parse_scenario(fleet_scenes.room(25, 12, 21))
    p = plan(scn)
    assert any("placed on attempt 3" in n for n in p.notes)
    check_fleet(scn, p)


def _start_keeping(scn, p):
    """Pairs (i, k) of robot indices where robot i comes within distance + ring / 2 of robot k's start (k not
    starting near i's goal, where i parks) at some sample of the plan: the starts i does not keep clear of."""
    need = 2 * scn.robot.radius + scn.clearance
    out = set()
    for i, r in enumerate(p.robots):
        xy = r.reference.xy
        for k, task in enumerate(scn.robots):
            if k == i or np.hypot(*(np.asarray(task.start) - xy[-1])) < need + coordination._RING:
                continue
            if np.hypot(*(xy - np.asarray(task.start)).T).min() < need + 0.45 * coordination._RING:
                out.add((i, k))
    return out


def test_revised_prioritised_planning_keeps_every_robot_clear_of_the_starts_of_the_robots_after_it(monkeypatch):
    """The planner's fourth attempt (``avoid_later_starts``, revised prioritised planning, Cap et al. 2015): every
    robot keeps clear of the starts of all robots placed after it (but those near its own goal). So of any two
    robots, one never comes near the other's start; the first attempt's plan of the same room has pairs that do.
    The plan keeps every property of a fleet plan. (The first three attempts are made to fail; no neighbourhood
    search, further priority orders nor last pass, which place robots against the others' motions only.)"""
    from mrnav_planner.fleet import space_time
    from test_fleet_coordination import check_fleet

    scn = parse_scenario(random_document(3, size=7.0, robots=12, obstacles=6))
    cfg = PlannerConfig(neighbourhood_rounds=0, order_rounds=0, one_by_one_rounds=0)
    plain = plan(scn, seed=3, config=cfg)
    near = _start_keeping(scn, plain)
    assert any((k, i) in near for i, k in near)  # both robots of a pair come near the other's start
    real = space_time.attempt
    seen = []

    def fourth(scn_, cfg_, first, settings, *rest):
        seen.append(settings.avoid_later_starts)
        if not settings.avoid_later_starts:
            raise coordination.CoordinationError(1, 0, (1.0, 2.0), "made up for the test")
        return real(scn_, cfg_, first, settings, *rest)

    monkeypatch.setattr(space_time, "attempt", fourth)
    p = plan(scn, seed=3, config=cfg)
    assert seen == [False, False, False, True]
    assert any("placed on attempt 4" in n for n in p.notes)
    check_fleet(scn, p)
    near = _start_keeping(scn, p)
    assert not any((k, i) in near for i, k in near)
