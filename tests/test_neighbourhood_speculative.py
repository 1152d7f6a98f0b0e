"""The neighbourhood search with rounds run ahead in forked children (fleet/speculative.py): exactly the serial result.

Core tests (no ROS), on the generated open rooms of tests/test_neighbourhood.py: the speculative search
(2 and 3 processes) returns the serial search's plan, counts and progress lines, with kept and failed
rounds among them; a child that dies, raises or never answers is replaced by the round run in this
process and the result is still the same; every child is reaped, also when this process's own round raises.
"""
from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet import neighbourhood, speculative
from mrnav_planner.fleet.coordination import Coordinator

from test_neighbourhood import _coordinator, _room

ROUNDS = dict(rounds=16, size=5, patience=8)


class _Logged(Coordinator):
    """A coordinator that keeps every progress line (not only one a second)."""

    def _report(self, text: str) -> None:
        self.lines.append(text)


def _search(n: int, seed: int, workers: int, **kwargs):
    """(Result, progress lines) of the search on the generated room (n robots, seed), planned afresh."""
    first = _room(seed, n)
    base = _coordinator(first)
    coord = _Logged(first, base.detour, base.cfg)
    coord.lines = []
    placed, order, _ = coord.run(list(range(n)))
    coord.lines.clear()
    kwargs.setdefault("ahead_from", 0.0)  # every round ahead, however quick (these rooms' rounds take milliseconds)
    res = neighbourhood.improve(coord, placed, seed=seed, order=order, workers=workers, **ROUNDS, **kwargs)
    return res, coord.lines


def _same(a: neighbourhood.Result, b: neighbourhood.Result) -> bool:
    return (a.rounds, a.kept, a.before, a.after) == (b.rounds, b.kept, b.before, b.after) and all(
        np.array_equal(p.xy, q.xy) and np.array_equal(p.yaw, q.yaw) and p.waited == q.waited
        and p.option.label == q.option.label for p, q in zip(a.placed, b.placed))


@pytest.fixture
def children(monkeypatch):
    """The children forked during a test: {"pids": [...], "answers": n, "lost": n, "kept": n, "remembered": n,
    "built": n} (answers read, rounds lost, answers that improved the plan, placements they brought back for
    the memo, detours for the builder's cache)."""
    seen = {"pids": [], "answers": 0, "lost": 0, "kept": 0, "remembered": 0, "built": 0}
    init, result = speculative.Ahead.__init__, speculative.Ahead.result

    def spy_init(self, job, known):
        init(self, job, known)
        seen["pids"].append(self.pid)

    def spy_result(self, wait):
        try:
            got = result(self, wait)
        except speculative.Lost:
            seen["lost"] += 1
            raise
        seen["answers"] += 1
        seen["kept"] += isinstance(got[0], list) and any(a is not None for a in got[0])  # (a chain of rounds)
        seen["remembered"] += len(got[1])
        seen["built"] += len(got[2])
        return got

    monkeypatch.setattr(speculative.Ahead, "__init__", spy_init)
    monkeypatch.setattr(speculative.Ahead, "result", spy_result)
    return seen


def _all_reaped(pids) -> bool:
    """True when none of ``pids`` is a child of this process any more (neither running nor a zombie)."""
    for pid in pids:
        try:
            os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            continue
        return False
    return True


def test_rounds_run_ahead_give_the_serial_result_and_progress(children):
    # four generated rooms, searched serially and with 2 and 3 processes
    for n, seed in [(10, 1), (12, 3), (15, 1), (15, 3)]:
        forked = len(children["pids"])
        serial, serial_lines = _search(n, seed, workers=1)
        assert len(children["pids"]) == forked  # one process: no fork
        assert serial.kept >= 1 and serial.rounds > serial.kept, "kept and failed rounds both, or the test shows little"
        for workers in (2, 3):
            got, lines = _search(n, seed, workers)
            assert _same(got, serial), (n, seed, workers)
            assert lines == serial_lines, (n, seed, workers)  # from this process, in the serial order
    assert children["answers"] > 0 and children["lost"] == 0
    assert children["kept"] > 0, "no child's round improved the plan: the test shows little"
    assert children["remembered"] > 0  # placements for the memo came back
    assert _all_reaped(children["pids"])


def _die():
    os._exit(3)


def _raise():
    raise RuntimeError("a child's round failed")


def _hang():
    signal.pause()  # until the parent's SIGKILL


@pytest.mark.parametrize("fault", [_die, _raise, _hang])
def test_a_lost_child_is_replaced_by_the_round_run_here(fault, monkeypatch, children):
    serial, serial_lines = _search(12, 3, workers=1)
    monkeypatch.setattr(speculative, "_in_child", fault)
    got, lines = _search(12, 3, workers=2, child_wait=0.0)  # a hung child: killed after 10 x the parent's round
    assert _same(got, serial) and lines == serial_lines
    assert children["lost"] > 0 and children["answers"] == 0
    assert _all_reaped(children["pids"])


def test_no_child_is_left_when_this_process_round_raises(monkeypatch, children):
    parent = os.getpid()
    real = neighbourhood._attempt
    calls = []

    def failing(*args):
        if os.getpid() == parent:
            calls.append(1)
            if len(calls) == 3:
                raise KeyboardInterrupt  # not an Exception either: the children go all the same
        return real(*args)

    monkeypatch.setattr(neighbourhood, "_attempt", failing)
    with pytest.raises(KeyboardInterrupt):
        _search(15, 1, workers=3)
    assert len(children["pids"]) >= 2
    assert _all_reaped(children["pids"])


def test_answers_come_back_pointing_at_the_parents_objects():
    # objects that existed before the fork come back as the very objects (the memo compares by identity),
    # new ones as equal copies; None is not taken for a known object
    old = np.arange(6.0).reshape(3, 2)
    known = speculative.registry([old])
    child = speculative.Ahead(lambda: {"old": old, "new": old * 2.0, "none": None}, known)
    pid = child.pid
    got = child.result(60.0)
    assert got["old"] is old and np.array_equal(got["new"], old * 2.0) and got["none"] is None
    assert _all_reaped([pid])


def test_the_worker_count_is_validated():
    assert PlannerConfig().search_workers == 0  # the cores
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="search_workers"):
            PlannerConfig(search_workers=bad)


def test_a_bounded_run_is_told_from_the_same_run_without_the_bound():
    # speculative.bounded_run replays the bound's checks on the unbounded run's answer: for bounds that stop
    # the run at various robots and bounds it beats, the answer is the bounded run's own
    from mrnav_planner.fleet.coordination import CoordinationError

    told = {"stops": 0, "completes": 0, "unknown": 0}
    for seed in (1, 2, 3):
        first = _room(seed, 12)
        coord = _coordinator(first)
        for order in (list(range(12)), list(range(12))[::-1],
                      [int(i) for i in np.random.default_rng(seed).permutation(12)]):
            try:
                got = coord.run(order, reorders=0)
            except CoordinationError:
                told["unknown"] += 1
                continue
            makespan, total = neighbourhood.fleet_cost(got[0])
            for bound in ((makespan, total), (makespan, total + 1), (makespan + 1, 0), (makespan - 1, 10 ** 9),
                          (makespan, total - 40), (makespan, total - 400)):
                try:
                    real = coord.run(order, bound=bound, reorders=2)
                except CoordinationError:
                    real = None
                guess = speculative.bounded_run(coord, order, got, bound)
                assert guess is not speculative.UNKNOWN
                assert (guess is None) == (real is None), (seed, order, bound)
                if real is not None:
                    assert list(real[1]) == list(guess[1]) and all(
                        np.array_equal(p.xy, q.xy) for p, q in zip(real[0], guess[0]))
                told["stops" if real is None else "completes"] += 1
    assert told["stops"] > 0 and told["completes"] > 0
    # an answer that changed the priority order cannot tell
    placed, order, _ = got
    assert speculative.bounded_run(coord, order[::-1], (placed, order, []), (10 ** 9, 10 ** 9)) is speculative.UNKNOWN
    assert speculative.bounded_run(coord, order, (placed, order, ["priority order changed"]), (0, 0)) \
        is speculative.UNKNOWN


def test_the_planner_gives_the_same_plan_with_one_or_two_search_processes(children):
    # the whole space-time pipeline on a generated room: both priority orders, the neighbourhood search
    from mrnav_sim.model.scenario import parse_scenario
    from mrnav_planner.planner import plan
    from mrnav_planner.randmaps import random_document

    scn = parse_scenario(random_document(1, size=6.0, robots=10, obstacles=4))
    serial = plan(scn, seed=1, config=PlannerConfig(search_workers=1))
    assert not children["pids"]
    forked = plan(scn, seed=1, config=PlannerConfig(search_workers=2))
    assert children["answers"] > 0 and _all_reaped(children["pids"])
    assert children["built"] > 0  # the detours built in the children came back
    assert any("neighbourhood rounds" in n for n in serial.notes)
    assert forked.notes == serial.notes
    for a, b in zip(serial.robots, forked.robots):
        assert a.notes == b.notes
        for field in ("t", "x", "y", "yaw"):
            assert np.array_equal(getattr(a.reference, field), getattr(b.reference, field)), (a.name, field)


def test_no_fork_possible_means_the_rounds_run_here(monkeypatch, children):
    serial, serial_lines = _search(12, 3, workers=1)

    def no_fork():
        raise OSError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(os, "fork", no_fork)
    got, lines = _search(12, 3, workers=2)
    assert _same(got, serial) and lines == serial_lines
    assert children["lost"] > 0 and children["pids"] == [0] * len(children["pids"])


def test_quick_rounds_are_not_run_ahead(children):
    # rounds quicker than ahead_from run here, one after the other (only the first is run ahead: nothing is
    # known of the rounds' time before it); the same result
    serial, _ = _search(12, 3, workers=1)
    got, _ = _search(12, 3, workers=2, ahead_from=1e9)
    assert _same(got, serial) and len(children["pids"]) == 1
