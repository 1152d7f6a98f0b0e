"""Solo paths planned by forked worker processes: the same plan as in one process (no ROS)."""
from __future__ import annotations

import os
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest

from mrnav_planner.config import PlannerConfig
from mrnav_planner.path import parallel, quarter_orbits
from mrnav_planner.planner import PlanningError, plan
from mrnav_planner.randmaps import random_scenario


def _square_or_fail(i: int) -> int:
    if i in (3, 5):
        raise PlanningError(f"robot{i + 1}", f"no path for job {i}")
    return i * i


def test_ordered_map_keeps_index_order_and_raises_the_first_failure_as_a_serial_loop_would():
    seen = []
    got = parallel.ordered_map(lambda i: i * i, 7, 2, lambda i, r: seen.append((i, r)))
    assert got == [i * i for i in range(7)] and seen == list(enumerate(got))
    for workers in (1, 2):
        seen.clear()
        with pytest.raises(PlanningError) as info:
            parallel.ordered_map(_square_or_fail, 7, workers, lambda i, r: seen.append(i))
        assert (info.value.robot, info.value.reason) == ("robot4", "no path for job 3")
        assert seen == [0, 1, 2], "results before the failure are reported, in order"
    assert parallel.worker_count(0) >= 1 and parallel.worker_count(3) == 3


def test_failures_never_leave_the_pool_hanging():
    """A failing job, repeated, and a worker that dies: each run returns (the pool used to be able to hang)."""
    for _ in range(20):
        with pytest.raises(PlanningError):
            parallel.ordered_map(_square_or_fail, 7, 3)
    with pytest.raises(BrokenProcessPool):
        parallel.ordered_map(lambda i: os._exit(3) if i == 2 else i, 5, 2)
    assert parallel.ordered_map(lambda i: -i, 4, 2) == [0, -1, -2, -3], "the next run works"


def test_a_fleet_planned_by_two_workers_is_the_plan_of_one_process():
    scn = random_scenario(11, 10.0, 8, 10)
    serial = plan(scn, seed=4, config=PlannerConfig(solo_workers=1))
    pooled = plan(scn, seed=4, config=PlannerConfig(solo_workers=2, solo_workers_from=2))
    assert [r.name for r in pooled.robots] == [r.name for r in serial.robots]
    for a, b in zip(serial.robots, pooled.robots):
        assert np.array_equal(a.qo_waypoints, b.qo_waypoints) and np.array_equal(a.waypoints, b.waypoints)
        assert np.array_equal(a.reference.t, b.reference.t) and np.array_equal(a.reference.xy, b.reference.xy)
        assert a.cost_history == b.cost_history and a.notes == b.notes
    assert pooled.notes == serial.notes
    assert any(r.qo_waypoints.shape[0] > 2 for r in pooled.robots), "some robot must need the cell search"


def test_the_workers_goal_trees_come_back_for_the_coordination():
    scn = random_scenario(12, 10.0, 4, 10)
    cfg = PlannerConfig(solo_workers=2, solo_workers_from=2)
    from mrnav_planner.path import solo
    from mrnav_planner.path.clearance import SafeModel

    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    singles = solo.solo_paths(scn, cfg, model, [1, 2, 3, 4], None)
    searched = {tuple(s.qo[-1]) for s in singles if len(s.qo) > 2}
    assert searched, "some robot must need the cell search"
    assert {key[:2] for key in quarter_orbits.cached_trees(model)} == searched


def test_worker_settings_are_checked():
    for bad in ({"solo_workers": -1}, {"solo_workers": 1.5}, {"solo_workers_from": 1}, {"solo_workers": True}):
        with pytest.raises(ValueError):
            PlannerConfig(**bad)
