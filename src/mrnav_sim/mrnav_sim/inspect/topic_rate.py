"""Receipt-rate statistics of a topic, as ``ros2 topic hz`` prints them (pure, no ROS).

Times are wall-clock receipt times [s]; the window counts receipt intervals.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Optional

DEFAULT_WINDOW = 10000
"""Default window [number of receipt intervals], as ``ros2 topic hz``."""


@dataclass(frozen=True)
class RateStats:
    """Receipt-rate statistics over a window of intervals (``ros2 topic hz`` figures).

    Attributes
    ----------
    rate : float
        1 / mean interval [Hz] (0 when the mean is 0).
    min_delta, max_delta, std_dev : float
        Smallest, largest interval and population standard deviation [s].
    window : int
        Number of intervals used.
    """

    rate: float
    min_delta: float
    max_delta: float
    std_dev: float
    window: int

    def format(self) -> str:
        """The two lines ``ros2 topic hz`` prints."""
        return (
            f"average rate: {self.rate:.3f}\n"
            f"\tmin: {self.min_delta:.3f}s max: {self.max_delta:.3f}s "
            f"std dev: {self.std_dev:.5f}s window: {self.window}"
        )


class RateMeter:
    """Receipt intervals of a topic and the once-per-period report of ``ros2 topic hz``.

    Parameters
    ----------
    window : int
        Number of most recent intervals kept (>= 1).
    period : float
        Minimum time between two reports [s] (``ros2 topic hz``: 1 s).
    """

    def __init__(self, window: int = DEFAULT_WINDOW, period: float = 1.0) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self._intervals: deque[float] = deque(maxlen=window)
        self._period = float(period)
        self._last: Optional[float] = None
        self._last_report: Optional[float] = None
        self.messages = 0

    def add(self, t: float) -> None:
        """Record one message received at time ``t`` [s] (monotonic clock).

        A time earlier than the previous one (a clock reset) restarts the window.
        """
        self.messages += 1
        if self._last is None or t < self._last:
            self._intervals.clear()
            self._last_report = None
        else:
            self._intervals.append(t - self._last)
        self._last = t

    def stats(self) -> Optional[RateStats]:
        """Statistics of the current window, or None before the second message."""
        n = len(self._intervals)
        if n == 0:
            return None
        mean = sum(self._intervals) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in self._intervals) / n)
        return RateStats(
            rate=1.0 / mean if mean > 0.0 else 0.0,
            min_delta=min(self._intervals),
            max_delta=max(self._intervals),
            std_dev=std,
            window=n,
        )

    def report(self) -> Optional[RateStats]:
        """Statistics when a report is due, else None.

        As in ``ros2 topic hz``: the first call with data only sets the reference time;
        then a report is due once a message arrived ``period`` after the last report.
        """
        if not self._intervals:
            return None
        assert self._last is not None
        if self._last_report is None:
            self._last_report = self._last
            return None
        if self._last < self._last_report + self._period:
            return None
        self._last_report = self._last
        return self.stats()
