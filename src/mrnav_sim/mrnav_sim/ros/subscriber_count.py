"""A publisher's count of matched subscriptions, asked of the middleware at most every so often (ROS adapter).

Nodes that publish a message only while someone listens (the simulator's ``ground_truth``, a controller's
``tracking_error``, the in-process hand-off's DDS copy) asked ``Publisher.get_subscription_count()`` for
every message: in lockstep with 100 robots that is hundreds of calls per step, each taking the
middleware's lock the DDS threads also hold, 1 to 15 us each (the 100-robot profile of issue 12: about a
tenth of the simulator's step). Matching changes on the time scale of DDS discovery (tens of ms and more),
so the count is refreshed once per ``period`` of wall-clock time, and at once after :meth:`refresh`.

The period is 0.5 s: a composed 100-robot graph asks about 600 such counts in every step, and with 0.05 s they
made about 8000 middleware calls in a 0.7 s mission (5 us each, about 6 % of it). The readers that must see
every message (the bag recorder, a peer bridge, the launcher) are matched before simulated time starts, and the
simulator and the container call :meth:`refresh` then; a reader that joins later (``ros2 topic echo``) may miss
the first half second, which DDS discovery takes anyway.
"""
from __future__ import annotations

import time

DEFAULT_PERIOD_S = 0.5
"""Largest age [s] of a cached count: a subscriber that just matched misses at most this much."""


class SubscriberCount:
    """``count()``: the matched-subscription count of ``publisher``, at most ``period_s`` [s] old."""

    __slots__ = ("_publisher", "_period", "_count", "_next")

    def __init__(self, publisher, period_s: float = DEFAULT_PERIOD_S) -> None:
        self._publisher = publisher
        self._period = period_s
        self._count = 0
        self._next = -1.0  # monotonic time [s] of the next real query

    def count(self) -> int:
        """Matched subscriptions of the publisher (the middleware's answer of at most ``period_s`` ago)."""
        now = time.monotonic()
        if now >= self._next:
            self._count = self._publisher.get_subscription_count()
            self._next = now + self._period
        return self._count

    def refresh(self) -> None:
        """Ask the middleware again at the next :meth:`count` (e.g. when simulated time starts)."""
        self._next = -1.0
