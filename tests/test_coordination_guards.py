"""The fleet coordination's guards: ``coordination_time_limit`` bounds the whole coordination, not each run of the
coordinator alone; a velocity tuning too large for memory ends the plan in words.

A 200-robot room ran 400 s past the documented 120 s: every run of the coordinator measured its own time from its
own start, and the attempts, priority orders, searches and phases after one another each stayed under the limit.
Now :func:`.space_time.coordinate` sets one deadline for all of its runs, and the stages after the one-phase attempts
(two phases, bays, one robot at a time) get only what is left. The clocks are replaced, so nothing here waits."""

from __future__ import annotations

import itertools
import time
import types
from pathlib import Path

import pytest

from mrnav_sim.model.scenario import load_scenario
from mrnav_planner import phases
from mrnav_planner import planner
from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningTimeout
from mrnav_planner.fleet import coordination, space_time
from mrnav_planner.planner import plan

SWAP = Path(__file__).resolve().parents[1] / "config" / "swap_two_robots.yaml"


def test_every_attempt_of_one_fleet_plan_shares_one_deadline(monkeypatch):
    """The deadline is set once, from the limit, and every attempt's settings carry that same one; without a
    limit there is none."""
    real = space_time.attempt
    seen = []

    def failing_twice(scn, cfg, first, settings, *rest):
        seen.append(settings.deadline)
        if len(seen) <= 2:
            raise coordination.CoordinationError(1, 0, (1.0, 2.0), "made up for the test")
        return real(scn, cfg, first, settings, *rest)

    monkeypatch.setattr(space_time, "attempt", failing_twice)
    before = time.monotonic()
    plan(load_scenario(SWAP), config=PlannerConfig(coordination_time_limit=50.0))
    assert len(seen) == 3 and len(set(seen)) == 1, seen
    assert before + 50.0 <= seen[0] <= time.monotonic() + 50.0
    seen.clear()
    plan(load_scenario(SWAP), config=PlannerConfig(coordination_time_limit=0.0))
    assert seen == [0.0, 0.0, 0.0]


def test_a_run_gives_up_once_the_fleet_plans_deadline_has_passed_though_the_run_itself_has_just_begun(monkeypatch):
    """The clock reads 0 s when the deadline is set and 1000 s from then on: the first run of the coordinator gives
    up at once (measured from its own start it would have had 120 s), and the planner exits with the timeout."""
    reads = itertools.chain([0.0], itertools.repeat(1000.0))
    clock = types.SimpleNamespace(monotonic=lambda: next(reads))
    monkeypatch.setattr(space_time, "time", types.SimpleNamespace(monotonic=clock.monotonic,
                                                                   perf_counter=lambda: 0.0))
    monkeypatch.setattr(coordination, "time", clock)
    with pytest.raises(PlanningTimeout, match="gave up after 120 s of coordination"):
        plan(load_scenario(SWAP), config=PlannerConfig(coordination_time_limit=120.0))


def test_the_stages_after_the_one_phase_attempts_get_only_what_is_left_of_the_limit(monkeypatch):
    """Every one-phase attempt fails; the planner's clock then reads 200 s since the coordination began, past the
    120 s limit: no two-phase plan is begun, and the timeout says what failed before. With time left, the two
    phases are tried and given only the rest of the limit."""
    def failing(*args, **kwargs):
        raise coordination.CoordinationError(1, 0, (1.0, 2.0), "made up for the test")

    monkeypatch.setattr(space_time, "attempt", failing)
    given = []

    def two_phases(scn, cfg, *rest):
        given.append(cfg.coordination_time_limit)
        return None, "not made in this test"

    monkeypatch.setattr(phases, "in_two_phases", two_phases)
    monkeypatch.setattr(phases, "in_bay_phases", lambda *args: (None, 0))
    monkeypatch.setattr(planner.one_at_a_time, "plan_moves", lambda *args, **kwargs: (None, "not made"))
    reads = itertools.chain([0.0, 0.0], itertools.repeat(200.0))  # (plan's start, the coordination's, then later)
    monkeypatch.setattr(planner, "time", types.SimpleNamespace(perf_counter=lambda: next(reads)))
    with pytest.raises(PlanningTimeout, match=r"gave up after 120 s of coordination \(no attempt placed the fleet in "
                                              r"one phase: cannot get past robot robot1 near \(1.00, 2.00\) m: made up for the test\)"):
        plan(load_scenario(SWAP), config=PlannerConfig(coordination_time_limit=120.0))
    assert given == []
    reads = itertools.chain([0.0, 0.0], itertools.repeat(30.0))
    monkeypatch.setattr(planner, "time", types.SimpleNamespace(perf_counter=lambda: next(reads)))
    with pytest.raises(planner.PlanningError, match="made up for the test"):
        plan(load_scenario(SWAP), config=PlannerConfig(coordination_time_limit=120.0))
    assert given == [90.0]


def test_a_velocity_tuning_too_large_for_memory_ends_the_plan_with_its_figures(monkeypatch):
    """A sample time far finer than the paper's made one tuning's states grow past 16 GB (the kernel's OOM killer
    ended the plan). The sweep now gives up at ``MAX_SWEEP_BYTES`` (made small here: the swap's tunings at T = 0.1 s
    need more than 1 kB), and the planner stops at once, naming the robot and what to change, without trying the
    further attempts or the two phases."""
    from mrnav_planner.errors import PlanningTooLarge
    from mrnav_planner.fleet import velocity_tuning

    monkeypatch.setattr(velocity_tuning, "MAX_SWEEP_BYTES", 1000)
    tried = []
    monkeypatch.setattr(phases, "in_two_phases", lambda *args: tried.append(args) or (None, "not made"))
    with pytest.raises(PlanningTooLarge, match=r"robot robot\d: the fleet coordination's velocity tuning outgrew "
                                               r"9.31e-07 GiB after \d+ of up to \d+ samples \(\d+ speed levels, "
                                               r"\d+ stations .* apart along [\d.]+ m\); plan with a larger max_acceleration"):
        plan(load_scenario(SWAP))
    assert tried == []


def test_too_many_speed_levels_are_refused_in_words():
    """``max_acceleration: 1e-6`` asked for 1 500 000 speed levels (numpy: 'Unable to allocate 3.73 GiB')."""
    from mrnav_planner.errors import PlanningTooLarge

    with pytest.raises(PlanningTooLarge, match=r"would need 1500000 speed levels \(speed 0.15 m/s / \(max_acceleration "
                                               r"1e-06 m/s\^2 x sample time 0.1 s\)\), more than 1000"):
        plan(load_scenario(SWAP), config=PlannerConfig(max_acceleration=1e-6))
