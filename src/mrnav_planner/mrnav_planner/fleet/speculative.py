"""Work run ahead in a forked child process; its answer is used only when the parent finds it needs it.

Speculative execution for searches whose steps mostly fail (:mod:`.neighbourhood`): while this process
runs one step, a child forked from it runs the next as if this one fails. If it does fail, the child's
answer is exactly what this process would have computed next; if not, the child is killed unread.

The mechanics, kept deliberately plain (no ``multiprocessing``: its pools' ``terminate`` can kill a
worker that holds a queue lock and then wait for that lock for ever, see :mod:`..path.parallel`):

* :class:`Ahead` forks with ``os.fork()`` and gives the child its own pipe. The child turns its
  garbage collector off (so no finalizer of an inherited object, e.g. a ROS handle, runs in it), runs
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
  Either way the child is reaped (``waitpid``): no zombies.
"""
from __future__ import annotations

import gc
import io
import os
import pickle
import select
import signal
import time
from typing import Callable, Iterable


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
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: compute, write, leave; it never returns into the caller's code
            status = 1
            try:
                os.close(read)
                gc.disable()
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
