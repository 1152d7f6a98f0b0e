"""Work run ahead in a forked child process; its answer is used only when the parent finds it needs it.

Speculative execution for searches whose steps mostly fail (:mod:`.neighbourhood`): while this process
runs one step, a child forked from it runs the next as if this one fails. If it does fail, the child's
answer is exactly what this process would have computed next; if not, the child is killed unread.

The mechanics, kept deliberately plain (no ``multiprocessing``: its pools' ``terminate`` can kill a
worker that holds a queue lock and then wait for that lock for ever, see :mod:`..path.parallel`):

* :class:`Ahead` forks with ``os.fork()`` and gives the child its own pipe. The child has its
  garbage collector off (:func:`..path.parallel.collector_off`, around the fork: no finalizer of an
  inherited object, e.g. a ROS handle, runs in it, not even during Python's after-fork handling), runs
  the job, writes ``(ok, answer)`` pickled to the pipe and leaves by ``os._exit`` (no atexit handlers,
  no flushing of inherited buffers, no logging). It takes no lock the parent could need: killing it
  with SIGKILL at any moment is safe.
* Objects that existed before the fork travel back as references, not copies: ``known`` ({id: object},
  see :func:`registry`) is held by the parent until the answer is read, so those ids stay its objects'
  ids; an answer that points at them points at the parent's very objects once read (callers that
  compare objects by identity, like the coordinator's memo, see the same objects as in a serial run).
* :meth:`Ahead.result` reads the answer; a child that died, raised or gave no answer within ``wait``
  seconds (then killed) raises :class:`Lost`, and the caller runs the job itself: the answer never
  depends on the child, only the time does. :meth:`Ahead.drop` kills a child whose work is not needed.
  Either way the child is reaped (``waitpid``): no zombies. When no child can be forked (no memory or
  processes left), the answer is :class:`Lost` as well.
* :func:`bounded_run`: a run of the coordinator bounded by a plan in hand (:meth:`.Coordinator.run`)
  told from the same run without the bound, which a child can start before the bound is known.

For the fleet coordinator (:func:`fork`, :func:`answer`): the child's job runs with the coordinator's
progress reports off, and the placements it remembered (:meth:`.Coordinator._remember`) come back with
its answer and join this process's memo in the order they were made, and so do the detours its
builder built (its ``built`` cache, when it has one): pure results (a remembered placement is only
kept where placing afresh gives the very same motion; a detour request always builds the same path),
valid whichever round or run asks next; without them the later rounds would compute them again.
"""
from __future__ import annotations

import io
import os
import pickle
import select
import signal
import time
from typing import Callable, Iterable, Sequence

from mrnav_planner.fleet import coordination
from mrnav_planner.fleet.coordination import Coordinator, Placed
from mrnav_planner.path.parallel import collector_off


WAIT = 60.0  # longest wait [s] for a child's answer beyond the parent's own work (then it is killed)


class Lost(RuntimeError):
    """The child gave no usable answer (it died, raised, or took too long): run its job here."""


def _in_child() -> None:
    """Called first thing in every child (a hook for tests: replace it to make children fail)."""


def registry(objects: Iterable) -> dict:
    """{id: object} of ``objects`` (pass everything a child's answer may point at that exists before the fork)."""
    return {id(o): o for o in objects}


_MISSING = object()  # (None is an object too: its id must not look known)


class _Pickler(pickle.Pickler):
    def __init__(self, fh, known: dict):
        super().__init__(fh, protocol=pickle.HIGHEST_PROTOCOL)
        self._known = known

    def persistent_id(self, obj):
        k = id(obj)
        return k if self._known.get(k, _MISSING) is obj else None


class _Unpickler(pickle.Unpickler):
    def __init__(self, fh, known: dict):
        super().__init__(fh)
        self._known = known

    def persistent_load(self, pid):
        return self._known[pid]


class Ahead:
    """``job()`` run in a child process forked now; ``known`` ({id: object}, :func:`registry`): the objects
    its answer comes back pointing at rather than copying."""

    def __init__(self, job: Callable[[], object], known: dict):
        self._known = known
        self.started = time.monotonic()
        self.pid, self._fd = 0, -1
        try:
            read, write = os.pipe()
        except OSError:  # (no descriptors left) no child: result() says Lost, the job runs here
            return
        try:
            with collector_off():  # (it stays off in the child, which leaves by os._exit)
                pid = os.fork()
        except OSError:  # (no memory or processes left) the same
            os.close(read)
            os.close(write)
            return
        if pid == 0:  # the child: compute, write, leave; it never returns into the caller's code
            status = 1
            try:
                os.close(read)
                _in_child()
                try:
                    payload = (True, job())
                except BaseException:  # the parent runs the job itself and sees the exception there
                    payload = (False, None)
                buf = io.BytesIO()
                _Pickler(buf, known).dump(payload)
                view = memoryview(buf.getbuffer())
                while len(view):
                    view = view[os.write(write, view):]
                status = 0
            finally:
                os._exit(status)
        os.close(write)
        self.pid, self._fd = pid, read

    def result(self, wait: float):
        """The job's answer, read from the child (waiting up to ``wait`` s for it); :class:`Lost` if there is none."""
        if self._fd < 0:
            raise Lost("no child could be forked")
        chunks = []
        deadline = time.monotonic() + wait
        try:
            while True:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([self._fd], [], [], left)[0]:
                    raise Lost(f"no answer from child {self.pid} within {wait:.1f} s")
                chunk = os.read(self._fd, 1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
        except BaseException:
            self.drop()
            raise
        pid, status = self.pid, self._reap()
        if status != 0:
            raise Lost(f"child {pid} ended with status {status}")
        try:
            ok, answer = _Unpickler(io.BytesIO(b"".join(chunks)), self._known).load()
        except Exception as exc:
            raise Lost(f"child {pid} sent an unreadable answer: {exc!r}") from None
        if not ok:
            raise Lost(f"child {pid} raised")
        return answer

    def drop(self) -> None:
        """Kill the child (SIGKILL: it holds nothing this process needs) and reap it; its work is not needed."""
        if self.pid:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:  # pragma: no cover - reaped elsewhere
                pass
            self._reap()

    def _reap(self) -> int:
        status = 0
        if self.pid:
            try:
                _, code = os.waitpid(self.pid, 0)
                status = os.waitstatus_to_exitcode(code)
            except ChildProcessError:  # pragma: no cover - reaped elsewhere
                pass
            self.pid = 0
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
        return status


def coordinator_objects(coord: Coordinator, placed: Sequence[Placed]) -> dict:
    """:func:`registry` of what a child's answer for ``coord`` may point at: the plan ``placed``, the first
    choices and every placement in the coordinator's memo (with the trajectories it was made against)."""
    objects: list = []

    def add(p: Placed) -> None:
        o = p.option
        objects.extend((p, p.xy, p.yaw, o, o.solo_xy, o.solo_yaw, o.curve, o.waypoints))

    for p in placed:
        add(p)
    for o in coord.first:
        objects.extend((o, o.solo_xy, o.solo_yaw, o.curve, o.waypoints))
    for entries in coord._memo.values():
        for e in entries:
            add(e["placed"])
            objects.extend(e["against"].values())
            objects.extend(e["looked"])
    return registry(objects)


def _builds(coord: Coordinator) -> dict:
    """The detour builder's cache {request: answer} (a dict ``built`` on it, as the planner's has), or {}."""
    built = getattr(coord.detour, "built", None)
    return built if isinstance(built, dict) else {}


def _remembering(coord: Coordinator, job: Callable[[], object]) -> tuple:
    """In a child: (``job()``, the placements ``coord`` remembered meanwhile [(robot, memo entry)], the detours
    its builder built meanwhile {request: answer})."""
    coord.progress = None  # a child reports nothing
    added: list = []
    remember = coord._remember
    built = _builds(coord)
    before = set(built)

    def recording(i, ahead, got):
        remember(i, ahead, got)
        added.append((i, coord._memo[i][-1]))

    coord._remember = recording
    out = job()
    return (out, [(i, {k: v for k, v in e.items() if k not in ("tree", "step")}) for i, e in added],
            {k: v for k, v in built.items() if k not in before})


def fork(coord: Coordinator, job: Callable[[], object], known: dict) -> Ahead:
    """``job()`` (work of ``coord``) run ahead in a child; ``known``: :func:`coordinator_objects` taken now."""
    return Ahead(lambda: _remembering(coord, job), known)


def answer(coord: Coordinator, child: Ahead, wait: float):
    """The answer of a :func:`fork` child (:meth:`Ahead.result`), the placements it remembered now in
    ``coord``'s memo (the latest ones kept, as :meth:`.Coordinator._remember` keeps them)."""
    out, added, built = child.result(wait)
    for i, entry in added:
        entries = coord._memo.setdefault(i, [])
        entries.append(entry)
        coordination.keep_latest(entries)
    cache = _builds(coord)
    for key, value in built.items():  # the same request builds the same path (the builder's own rule)
        cache.setdefault(key, value)
    return out


UNKNOWN = object()  # what :func:`bounded_run` returns when the unbounded run's answer cannot tell


def bounded_run(coord: Coordinator, order: Sequence[int], got: tuple, bound: tuple):
    """What ``coord.run(order, bound=bound)`` returns, told from ``got``, the answer of the same run without a
    bound: None where the bounded run stops (it raises :class:`.CoordinationError` then), ``got`` where it
    places every robot, :data:`UNKNOWN` when ``got`` cannot tell (it changed the priority order).

    A bound changes where a run stops, never what it places: the run checks it before each robot after
    the first, with the robots placed so far at their arrivals and the others at their solo durations
    (:meth:`.Coordinator.run`, default floors). When the unbounded run placed every robot in its first
    attempt, those are the very arrivals the bounded run meets, so its checks are replayed here.
    """
    placed, got_order, notes = got
    if list(got_order) != list(order) or notes:
        return UNKNOWN
    arrival = [len(p.xy) - 1 for p in placed]
    floor = [coord.solo_samples(i) for i in range(len(placed))]
    for rank in range(1, len(order)):
        done = [arrival[j] for j in order[:rank]]
        rest = [floor[j] for j in order[rank:]]
        if (max(done + rest), sum(done) + sum(rest)) >= tuple(bound):
            return None
    return got
