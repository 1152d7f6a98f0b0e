"""The launcher's bag recorder on a thread and executor of its own (ROS adapter).

The recorder is a bulk consumer: with 100 robots it takes about 400 rows a step, more Python work per step than
the whole lockstep round trip of the container. On the launcher's one executor, the mission monitor's messages
(controller statuses, step records, service answers) queued behind that backlog: the launcher saw the last
robot arrive seconds late, and all that time the simulator went on stepping parked robots, into the bag too (276
steps after a 67-step mission of 100 robots, 80 % of the bag). Here the recorder node spins its own executor on a
daemon thread, so the monitor on the launcher's executor sees each message as it comes; the recorder catches up
in its own time, and the launcher waits for it before the bag is closed (:meth:`RecorderThread.settle`).

*The garbage collector.* With the bag, a 100-robot mission of 67 steps had one full collection of the launcher's heap
(the rosbags type store, the recorder's 800 subscriptions and topics, rclpy, the plans: 170 to 214 ms holding the
GIL, measured in every run; none without the bag, whose launcher allocates less). Meanwhile neither the mission
monitor nor the recorder ran, and the simulator stepped on. So once the recorder takes its first per-robot step
message (simulated time runs; what the launcher built for the run exists), the thread freezes what the process holds
(``gc.freeze``: those objects are never scanned again; :meth:`RecorderThread.stop` unfreezes them): the collections
left scan what the mission allocates only.

The thread also looks for new topics itself (:meth:`BagRecorder.discover` every :attr:`RecorderThread.period`
seconds, and at once on :meth:`RecorderThread.discover_now`), so every call on the recorder's node is made on
this thread. What the launcher reads from the other thread (``topics``, ``last_message``, ``unanswered()``,
the writer's ``counts``) are copies made under the GIL.
"""
from __future__ import annotations

import gc
import sys
import threading
import time
from typing import Optional

from mrnav_sim.record.bag_recorder import BagRecorder
from mrnav_sim.ros.node_main import make_executor

SWITCH_INTERVAL_S = 0.0005  # [s] the launcher process's GIL switch interval while a recorder thread runs
SPIN_S = 0.02  # [s] longest wait of one executor round on the thread (how soon it sees a request or a stop)
FLUSH_PERIOD_S = 2.0  # [s] the bag's open chunk goes to disk at least this often (BagWriter.flush): a kill loses less


class RecorderThread:
    """Spin ``recorder.node`` on its own executor (of ``context``) on a daemon thread; discover every ``period`` s.

    Parameters
    ----------
    recorder : BagRecorder
        The recorder; its node must not be on any other executor.
    context : rclpy.context.Context
        The launcher's context.
    period : float
        Seconds between two :meth:`BagRecorder.discover` calls (may be changed while running).
    """

    def __init__(self, recorder: BagRecorder, context, period: float = 0.2) -> None:
        self.recorder = recorder
        self.period = float(period)
        self.error: Optional[BaseException] = None  # what ended the thread early, if anything
        self.frozen = False  # the process's objects were frozen for the collector (gc.freeze)
        self._executor = make_executor(context)
        self._executor.add_node(recorder.node)
        self._stop = threading.Event()
        self._asked = threading.Event()
        self._answered = threading.Event()
        # The recorder's Python work holds the GIL for up to the switch interval at a time (5 ms by default, most of
        # a 100-robot step): handed over sooner, the launcher's own messages are not held up behind it.
        self._switch_interval = sys.getswitchinterval()  # given back by stop()
        sys.setswitchinterval(min(self._switch_interval, SWITCH_INTERVAL_S))
        self._thread = threading.Thread(target=self._run, name="mrnav-recorder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        last, flushed = 0.0, time.monotonic()
        try:
            while not self._stop.is_set():
                if time.monotonic() - flushed >= FLUSH_PERIOD_S:  # what a kill must not take with it
                    self.recorder.writer.flush()
                    flushed = time.monotonic()
                if not self.frozen and self.recorder.lane_traffic:
                    gc.freeze()  # see *The garbage collector* in the module docstring
                    self.frozen = True
                if self._asked.is_set() or time.monotonic() - last >= self.period:
                    asked = self._asked.is_set()
                    self.recorder.discover()
                    last = time.monotonic()
                    if asked:
                        self._asked.clear()
                        self._answered.set()
                self._executor.spin_once(timeout_sec=SPIN_S)
        except BaseException as exc:  # noqa: BLE001 - kept for the launcher to report; the bag is closed anyway
            self.error = exc
            self._answered.set()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def discover_now(self, timeout: float = 2.0) -> bool:
        """Have the thread look for new topics now; True once it has (False after ``timeout`` seconds)."""
        if not self.alive:
            return False
        self._answered.clear()
        self._asked.set()
        return self._answered.wait(timeout)

    def settle(self, quiet: float, timeout: float) -> bool:
        """Wait until the recorder has taken nothing for ``quiet`` seconds (its backlog taken), at most ``timeout``
        seconds; True when it went quiet."""
        end = time.monotonic() + timeout
        while self.alive and time.monotonic() < end:
            if time.monotonic() - self.recorder.last_message >= quiet:
                return True
            time.sleep(min(quiet / 4, 0.05))
        return not self.alive or time.monotonic() - self.recorder.last_message >= quiet

    def stop(self, timeout: float = 5.0) -> None:
        """End the thread (it finishes its current round) and shut its executor down. Idempotent."""
        self._stop.set()
        self._thread.join(timeout)
        sys.setswitchinterval(self._switch_interval)
        if self.frozen and not self._thread.is_alive():
            gc.unfreeze()
            self.frozen = False
        try:
            self._executor.shutdown(timeout_sec=1.0)
        except Exception:  # noqa: BLE001 - already shut down with the context
            pass
