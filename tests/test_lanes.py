"""Lanes beside a robot's own path: shifted where the walls allow, narrowed where they come close, and the fleet
planner's use of them (robots that pass each other in an aisle instead of queueing at its end).

Core tests (no ROS). Every plan is checked with the exact between-samples separation test of
``test_fleet_coordination.check_fleet``.
"""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_sim.model.geometry import Rectangle, min_signed_distance
from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet.lanes import clipped_lane
from mrnav_planner.path.clearance import SafeModel
from mrnav_planner.planner import plan

from test_fleet_coordination import check_fleet

INFLATION = 0.2  # [m] the safety radius of the lanes' model


def _model(obstacles, bounds=(0.0, 0.0, 10.0, 4.0)):
    return SafeModel.build(bounds, obstacles, INFLATION)


def _turns(xy: np.ndarray) -> np.ndarray:
    """The heading change [rad] at each inner vertex of the polyline ``xy``."""
    d = np.diff(xy, axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    return np.abs((np.diff(a) + np.pi) % (2.0 * np.pi) - np.pi)


def test_a_lane_keeps_its_offset_in_the_open_and_narrows_beside_a_wall_without_zigzag():
    # eastwards along y = 2; a block whose edge comes to 0.1 m right of the path between x = 4 and 6
    line = np.column_stack([np.linspace(0.5, 9.5, 361), np.full(361, 2.0)])
    block = Rectangle.from_corners((4.0, 0.0), (6.0, 1.7))  # its inflated edge at y = 1.9
    model = _model([block])
    lane = clipped_lane(line, 0.4, 0.35, model.points_free, model.segments_free)
    assert lane is not None and model.points_free(lane).all()
    assert model.segments_free(lane[:-1], lane[1:]).all()
    shift = 2.0 - lane[:, 1]
    assert shift.min() >= -1e-9 and shift.max() == pytest.approx(0.4), "right of the path, at most the offset"
    away = (np.abs(lane[:, 0] - 5.0) > 2.5) & (lane[:, 0] > 2.0) & (lane[:, 0] < 8.0)
    assert np.allclose(shift[away], 0.4), "the whole offset in the open"
    beside = np.abs(lane[:, 0] - 5.0) < 0.9
    assert shift[beside].max() <= 0.1 + 1e-9, "no further right than the wall allows"
    # narrowing gradually: between neighbours at most a quarter of the offset (plus the bisection's 1 %)
    assert np.abs(np.diff(shift)).max() <= 0.25 * 0.4 + 0.01
    assert _turns(np.vstack([line[:1], lane, line[-1:]])).max() < np.pi / 3, "no sharp turn, no zigzag"
    # the same path with the block on its left: the left lane narrows, the right one keeps the whole offset
    left = clipped_lane(line, -0.4, 0.35, model.points_free, model.segments_free)
    assert left is not None and (lane[:, 1] <= 2.0 + 1e-9).all() and (left[:, 1] >= 2.0 - 1e-9).all()
    middle = (left[:, 0] > 2.0) & (left[:, 0] < 8.0)
    assert np.allclose(left[middle, 1], 2.4), "the block is not on its side"


def test_a_path_along_a_wall_has_no_lane_on_that_side_and_a_lane_into_a_corner_leaves_its_samples():
    # along a wall 0.2 m away (the safety radius): nothing can be shifted to its right
    line = np.column_stack([np.linspace(0.5, 9.5, 181), np.full(181, 0.2 + 1e-3)])
    model = _model([])
    assert clipped_lane(line, 0.4, 0.35, model.points_free, model.segments_free) is None
    left = clipped_lane(line, -0.4, 0.35, model.points_free, model.segments_free)
    assert left is not None and left[:, 1].max() == pytest.approx(0.601)
    # round a block's corner at the safety radius, shifted to the inside of the turn (towards the block): where
    # the lane cannot shift it is the path itself, sample for sample, and it never turns back
    block = Rectangle.from_corners((3.0, 0.0), (5.0, 1.5))
    model = _model([block])
    corner = np.array([[1.0, 2.5], [3.0, 1.7], [5.0, 1.7], [7.0, 2.5]])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(corner, axis=0).T))])
    at = np.linspace(0.0, along[-1], 400)
    path = np.column_stack([np.interp(at, along, corner[:, 0]), np.interp(at, along, corner[:, 1])])
    lane = clipped_lane(path, 0.4, 0.35, model.points_free, model.segments_free)  # right of eastwards: south
    assert lane is not None
    kept = [p for p in lane if np.any(np.all(np.isclose(path, p), axis=1))]
    assert kept, "the stretch beside the block keeps to the path's own samples"
    assert min_signed_distance([block], lane).min() >= INFLATION - 1e-6
    assert _turns(np.vstack([path[:1], lane, path[-1:]])).max() < np.pi / 3 + 1e-6


def _corridor_with_bays() -> dict:
    """A 14 m long, 0.9 m wide corridor (centres between y = 1.2 and 1.7 m: two robots pass side by side with
    0.15 m to spare) with two bays, two robots each way and one leaving a bay."""
    walls = [((1.0, 0.0), (15.0, 1.0)), ((1.0, 1.9), (4.5, 3.0)), ((5.7, 1.9), (10.0, 3.0)),
             ((11.2, 1.9), (15.0, 3.0)), ((4.5, 2.7), (5.7, 3.0)), ((10.0, 2.7), (11.2, 3.0))]
    return {"name": "corridor-bays", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 16.0, "ymax": 3.0},
            "clearance": 0.05, "nominal_speed": 0.3,
            "obstacles": [{"type": "rectangle", "min": list(a), "max": list(b)} for a, b in walls],
            "robots": [{"name": "east1", "start": [0.5, 1.45], "goal": [15.5, 1.0]},
                       {"name": "east2", "start": [0.5, 2.3], "goal": [15.5, 2.0]},
                       {"name": "west1", "start": [15.5, 1.45], "goal": [0.5, 0.6]},
                       {"name": "west2", "start": [15.5, 2.5], "goal": [0.5, 2.5]},
                       {"name": "bay1", "start": [5.1, 2.35], "goal": [15.5, 0.5]}]}


def test_robots_meeting_in_a_corridor_pass_in_lanes_instead_of_queueing_at_its_ends():
    scn = parse_scenario(_corridor_with_bays())
    lanes = plan(scn)
    check_fleet(scn, lanes)
    queued = plan(scn, config=PlannerConfig(lane_late=0.0))
    check_fleet(scn, queued)
    makespan = [max(r.reference.t[-1] for r in p.robots) for p in (lanes, queued)]
    assert any("a lane" in n for r in lanes.robots for n in r.notes), [r.notes for r in lanes.robots]
    assert not any("a lane" in n for r in queued.robots for n in r.notes)
    # without lanes the robots going west wait for those going east to leave the corridor (about 113 s against the
    # 53 s of the longest robot alone); in lanes they pass each other in it
    longest = 15.0 / scn.nominal_speed
    assert makespan[0] < 1.5 * longest < makespan[1], makespan


def test_swaps_through_a_doorway_that_no_priority_order_places_are_placed_keeping_right(monkeypatch):
    """``config/doorway_swaps.yaml``: five pairs swap places through one 0.8 m doorway (room for two robots side by
    side with 4.6 cm to spare). No attempt places the fleet on its first choices; the one that follows starts from
    every robot keeping right of its path (``space_time.FALLBACK_REORDERS``), so robots meeting in the door pass
    each other there instead of queueing: one phase, every pair apart, and ahead of the plan in two phases (every
    robot stepping aside first) in both makespan and sum of arrivals."""
    from pathlib import Path

    from mrnav_sim.model.scenario import load_scenario
    from mrnav_planner.fleet import space_time

    scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / "doorway_swaps.yaml")
    kept = plan(scn)
    check_fleet(scn, kept)
    assert any(n.startswith("placed keeping right after") for n in kept.notes), kept.notes
    assert not any("steps aside" in n for r in kept.robots for n in r.notes)
    monkeypatch.setattr(space_time, "FALLBACK_REORDERS", None)
    phases = plan(scn)
    assert any("placed in two phases" in n for n in phases.notes), phases.notes

    def cost(p):
        ends = [float(r.reference.t[-1]) for r in p.robots]
        return max(ends), sum(ends)

    assert cost(kept)[0] < cost(phases)[0] and cost(kept)[1] < cost(phases)[1], (cost(kept), cost(phases))


def test_a_lane_rejoining_the_path_at_tight_turns_has_no_leg_the_walls_were_not_asked_about():
    """A 100 m map's path (``random_scenario(5, 100.0, 10, 40)``'s robot2) that turns tightly round obstacle corners:
    with ``rejoin``, shifted via points where the lane would turn sharply go back onto the path, and every leg that
    is not the path's own (between two of its samples) is free. (Left out one after another, as without it, they
    leave a 21 m leg through the obstacles, from near the start to 35 m along, and no reference can be built along
    that lane.)"""
    from mrnav_planner.path.solo import plan_single
    from mrnav_planner.randmaps import random_scenario

    scn = random_scenario(5, 100.0, 10, 40)
    cfg = PlannerConfig()
    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    xy = plan_single(scn, cfg, scn.robots[1], model, scn.obstacles, np.random.default_rng(0)).timed.xy
    need = 2 * scn.robot.radius + scn.clearance
    own = {tuple(p) for p in xy}
    for offset in (need + 0.05, -(need + 0.05), 0.5 * (need + 0.05), -0.5 * (need + 0.05)):
        lane = clipped_lane(xy, offset, need, model.points_free, model.segments_free, rejoin=True)
        assert lane is not None
        chain = np.vstack([xy[:1], lane, xy[-1:]])
        assert np.hypot(*np.diff(chain, axis=0).T).max() < 4 * 0.25, "a leg skips a stretch of the path"
        theirs = np.array([not (tuple(a) in own and tuple(b) in own) for a, b in zip(chain[:-1], chain[1:])])
        assert theirs.sum() > 10 and model.segments_free(chain[:-1][theirs], chain[1:][theirs]).all()
        shifted = np.array([tuple(p) not in own for p in chain[1:-1]])
        assert _turns(chain)[shifted].max() <= np.pi / 6 + 1e-6  # (the path's own samples may turn more)


def test_the_lanes_are_bounded_by_the_plan_the_neighbourhood_search_started_from():
    """A bound stops the lanes' run before the priority changes that make lanes pay, so a search that shortened the
    plan in hand a little must not tighten it: in the 25-robot room of seed 10 (``bench/fleet_scenes.room(25, 6,
    10)``) the search took the plan from (121.3 s, 1832.0 s) to (117.2 s, 1820.7 s), and the lanes' run bounded by
    the latter stopped, while bounded by the former it placed (110.4 s, 1650.3 s): 1522 s of arrivals in the end,
    not 1756 (24 s to plan, too long for the suite; the rule is asserted here)."""
    from mrnav_planner.fleet.space_time import _lanes_bound

    searched, before = (1172, 18207), (1213, 18320)  # (makespan, sum of arrivals) [samples]
    assert _lanes_bound(searched, before) == before
    assert _lanes_bound(searched, None) == searched, "no search (or a plan that beat it): the plan in hand"
    assert _lanes_bound(before, searched) == before, "never tighter than the plan in hand"
