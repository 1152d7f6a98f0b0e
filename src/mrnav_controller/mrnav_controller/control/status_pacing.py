"""When a controller publishes its periodic status: every period of simulated time, not faster than a wall period.

A controller's ``controller_status`` goes out on every state change and, otherwise, once per ``status_period`` of
simulated time. In a lockstep run far faster than real time (100 robots at 15 x, the paper mission at 100 x)
that is 15 to 100 statuses per robot and wall second, each a reliable send that wakes two or three other
processes (the launchers, the goal server): 10 to 24 % of a 100-robot lockstep step and up to 0.12 s of a
split paper mission went to them (docs/benchmarks/graph.md), while their readers show progress once a second.
So a periodic status also waits for ``wall_period`` of wall time since the last status; state changes never
wait. At real-time pacing (or slower than ``status_period / wall_period`` x real time) nothing changes.

Many controllers composed in one process send their periodic statuses together (they start together), and with
100 of them one round of statuses held a lockstep step up by about 90 ms (each status a reliable send to the
launcher's monitor and recorder and a take by the goal server in the same process): at 0.25 s of wall time apart
that was a third of the mission. So :func:`process_wall_period` stretches each controller's wall period until all
the controllers of the process together send at most ``status_wall_rate`` periodic statuses per wall second.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class StatusPacer:
    """The periodic-status rule of one controller (pure: the caller gives both clocks).

    ``period``: simulated seconds between periodic statuses (> 0). ``wall_period``: least wall seconds between a
    status and the next periodic one (>= 0; 0 = simulated time alone decides).
    """

    period: float
    wall_period: float = 0.0
    _last_t: float = -math.inf
    _last_wall: float = -math.inf

    def due(self, t: float, wall: float, changed: bool) -> bool:
        """Whether to publish now: ``t`` simulated time [s] of the sample (NaN: unknown, always publish),
        ``wall`` a monotonic wall clock [s], ``changed`` the state (or a fault's message) changed."""
        if changed or not math.isfinite(t):
            return True
        return t - self._last_t >= self.period - 1e-9 and wall - self._last_wall >= self.wall_period

    def published(self, t: float, wall: float) -> None:
        """Note a status published at simulated ``t`` [s] (NaN: the simulated clock is left as it was), wall [s]."""
        if math.isfinite(t):
            self._last_t = t
        self._last_wall = wall


def process_wall_period(own: float, controllers: int, rate: float) -> float:
    """Wall period [s] of one controller's periodic statuses when ``controllers`` (>= 1) share its process: at least
    ``own`` [s], and long enough that together they send at most ``rate`` [1/s] periodic statuses per wall second
    (``rate`` 0: ``own``)."""
    if rate <= 0:
        return own
    return max(own, controllers / rate)
