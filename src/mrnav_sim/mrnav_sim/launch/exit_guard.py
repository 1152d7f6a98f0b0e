"""The launcher's way out, bounded: once its results are written, the process ends, whatever the middleware does.

After the report the launcher tears its ROS side down (the executor drops every entity's callbacks, the observer
node and the context, that is its DDS participant, are destroyed), and the interpreter then finalizes (garbage
collection of the remaining rclpy handles, then the C++ static destructors of Fast DDS, e.g. its shared-memory
watchdog's thread join at ``exit()``). All of it runs in native code, much of it holding the GIL, and waits on
middleware locks and threads that the other participants of the domain keep busy just then (they leave the graph
at the same moment). Once under CI load a launcher printed its report, stopped its container and did not end for
over 240 s; a Python-level timeout cannot help there (its thread needs the GIL, and no signal handler runs while
the main thread is in native code).

:func:`arm` starts faulthandler's watchdog, a C thread that needs no GIL: if the teardown is still running
:data:`TEARDOWN_S` later, it writes every thread's Python stack to stderr and ends the process with exit code 1
(the results already written stand). The watchdog is stopped by :func:`disarm` once the teardown returns, and the
interpreter would cancel it anyway before the C++ static destructors run: :func:`leave` therefore ends the
process with the run's exit code as soon as its output is flushed, without the interpreter's finalization (the
kernel releases what is left: sockets, shared memory mappings, the domain's lock).
"""
from __future__ import annotations

import faulthandler
import os
import sys
from typing import NoReturn

TEARDOWN_S = 20.0
"""[s] longest teardown of the launcher's ROS side after its report (seconds normally, about 3 s measured on a loaded
2-core machine); ``MRNAV_TEARDOWN_S`` overrides it."""


def teardown_limit() -> float:
    """:data:`TEARDOWN_S`, or ``$MRNAV_TEARDOWN_S`` when that is a number > 0."""
    try:
        limit = float(os.environ.get("MRNAV_TEARDOWN_S", TEARDOWN_S))
    except ValueError:
        return TEARDOWN_S
    return limit if limit > 0 else TEARDOWN_S


def arm(limit: float | None = None) -> None:
    """End the process (exit code 1, every thread's stack on stderr) unless :func:`disarm` comes within ``limit``
    seconds (default :func:`teardown_limit`)."""
    faulthandler.dump_traceback_later(teardown_limit() if limit is None else limit, exit=True,
                                      file=sys.__stderr__)


def disarm() -> None:
    """Stop the watchdog of :func:`arm` (the teardown returned)."""
    faulthandler.cancel_dump_traceback_later()


def leave(code: int) -> NoReturn:
    """Flush the standard streams and end the process with ``code`` at once, without the interpreter's finalization
    (its garbage collection and the C++ static destructors, which no watchdog covers)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # (closed by its reader, or already closed)
            pass
    os._exit(code)
