"""Independent jobs ``0..n-1`` run in worker processes forked from this one, results in index order.

Used for the robots' solo paths (each robot's QOPSO path depends only on the map, its own task and
its own seed, so the answer does not depend on how many workers plan them). The workers are forked
(``multiprocessing`` "fork" context): they inherit the job function and everything it reads (the
scenario, the obstacle model) without pickling; only each job's result travels back. A job that
raises stops the run: its exception (it must pickle) is raised here, for the lowest index that
failed, as a serial loop would (jobs after it may have run in the meantime; their results are dropped).

The workers are never killed: on a failure the jobs not yet started are cancelled and the running ones
finish first. (``multiprocessing.Pool.terminate``, which the pool's context manager calls, can kill a
worker while it holds the result queue's lock and then wait for that lock for ever; that hung CI once.)
A worker that dies raises ``concurrent.futures.process.BrokenProcessPool`` instead of hanging.

The garbage collector never runs in a child on what it inherited (:func:`collector_off`, and the
workers' :func:`_child_start`): a finalizer of an inherited object, e.g. a ROS handle whose threads
did not follow the fork, can crash a child. (A worker of a pytest run that had made ROS nodes before
died so in CI: the collection that Python's own fork handling set off in the child segfaulted.)
"""
from __future__ import annotations

import contextlib
import gc
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Iterator, Optional

_job: Optional[Callable] = None  # the function the forked workers call, set only while a pool runs


def _run(i: int):
    return _job(i)  # type: ignore[misc]


@contextlib.contextmanager
def collector_off() -> Iterator[None]:
    """The garbage collector off while the block forks; after it, as it was in this process, off in a child.

    A child forked inside starts with the collector off, so the collection that an allocation in
    Python's own after-fork handling could set off does not run there on inherited garbage; the block's
    end leaves it off there too. A child that turns it back on must first :func:`gc.freeze` what it
    inherited (as :func:`_child_start` does).
    """
    was, pid = gc.isenabled(), os.getpid()
    gc.disable()
    try:
        yield
    finally:
        if was and os.getpid() == pid:
            gc.enable()


def _child_start() -> None:
    """First thing in every worker: what it inherited is frozen (never collected here), then collection resumes."""
    gc.freeze()
    gc.enable()


def worker_count(asked: int) -> int:
    """Workers for ``asked``: itself when >= 1, ``os.cpu_count()`` for 0."""
    return asked if asked >= 1 else max(1, os.cpu_count() or 1)


def ordered_map(job: Callable[[int], object], n: int, workers: int,
                on_result: Optional[Callable[[int, object], None]] = None) -> list:
    """``[job(0), ..., job(n - 1)]``, computed by ``workers`` forked processes (in this one for 1).

    ``on_result(i, result)`` is called here, in index order, as soon as result ``i`` and every one
    before it are in (for progress lines).
    """
    global _job
    out: list = []
    if workers <= 1 or n < 2:
        for i in range(n):
            out.append(job(i))
            if on_result is not None:
                on_result(i, out[-1])
        return out
    _job = job
    pool = ProcessPoolExecutor(min(workers, n), mp_context=multiprocessing.get_context("fork"),
                               initializer=_child_start)
    try:
        with collector_off():
            futures = [pool.submit(_run, i) for i in range(n)]  # the workers fork at the first submit
        for i, future in enumerate(futures):
            out.append(future.result())
            if on_result is not None:
                on_result(i, out[-1])
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _job = None
    return out
