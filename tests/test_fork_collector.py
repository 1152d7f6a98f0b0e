"""Forked children never collect the garbage they inherit (path/parallel.py, fleet/speculative.py; no ROS).

A finalizer of an inherited object can crash a child (CI lost a solo-path worker so: the collection set
off in the child by Python's own after-fork handling finalized something a pytest run's ROS nodes had
left). Here the inherited garbage is a cycle whose finalizer ends any process but the one that made it,
and the children's jobs collect explicitly: a child that saw the garbage would die.
"""
from __future__ import annotations

import gc
import os

import pytest

from mrnav_planner.fleet import speculative
from mrnav_planner.path import parallel


class _KillsAChild:
    """Part of a reference cycle; collected in any process but its maker's, it ends that process (status 3)."""

    def __init__(self):
        self.maker = os.getpid()
        self.me = self

    def __del__(self):
        if os.getpid() != self.maker:
            os._exit(3)


@pytest.fixture
def inherited_garbage():
    """A cycle of :class:`_KillsAChild` left uncollected (collector off) while the test forks; collected after."""
    was = gc.isenabled()
    gc.disable()
    _KillsAChild()
    try:
        yield
    finally:
        if was:
            gc.enable()
        gc.collect()


def _collect_and_tell(i: int) -> tuple:
    gc.collect()
    return i, gc.isenabled()


def test_pool_workers_collect_their_own_garbage_only(inherited_garbage):
    got = parallel.ordered_map(_collect_and_tell, 6, 2)
    assert got == [(i, True) for i in range(6)], "the workers live and collect (what they inherited is frozen)"


def test_the_collector_is_as_it_was_after_a_pool_and_after_a_child_ahead():
    for enabled in (True, False):
        (gc.enable if enabled else gc.disable)()
        try:
            parallel.ordered_map(lambda i: i, 3, 2)
            assert gc.isenabled() is enabled
            ahead = speculative.Ahead(lambda: 1, {})
            assert gc.isenabled() is enabled
            assert ahead.result(30.0) == 1
        finally:
            gc.enable()


def test_a_child_ahead_runs_with_the_collector_off(inherited_garbage):
    assert speculative.Ahead(gc.isenabled, {}).result(30.0) is False
    with pytest.raises(speculative.Lost, match="status 3"):  # (a child that collects does see the garbage)
        speculative.Ahead(gc.collect, {}).result(30.0)


def test_the_collector_is_off_in_the_block_and_stays_off_in_a_child_forked_there():
    read, write = os.pipe()
    with parallel.collector_off():
        assert not gc.isenabled()
        pid = os.fork()
    if pid == 0:  # the child: report the collector's state after the block, leave
        os.write(write, b"on" if gc.isenabled() else b"off")
        os._exit(0)
    os.close(write)
    told = os.read(read, 8)
    os.close(read)
    os.waitpid(pid, 0)
    assert gc.isenabled() and told == b"off"
