"""Time a robot spends in HOMING, from its controller's state changes (pure; used by the launcher and the report).

The controller publishes every state change stamped with the odometry sample it answered, so the
intervals spent in HOMING (the go-to-goal law after the reference's end) add up exactly.
"""
from __future__ import annotations

from typing import Optional


class HomingTimer:
    """Accumulates the simulated time [s] between entering and leaving HOMING."""

    def __init__(self) -> None:
        self.total = 0.0
        self.since: Optional[float] = None

    def update(self, homing: bool, t: float) -> None:
        """A status at simulated time ``t`` [s]: ``homing`` is whether its state is HOMING."""
        if homing and self.since is None:
            self.since = t
        elif not homing and self.since is not None:
            self.total += max(0.0, t - self.since)
            self.since = None

    def steps(self, dt: float, t_end: float) -> int:
        """Steps of ``dt`` [s] spent in HOMING, an unfinished interval counted up to ``t_end`` [s]."""
        total = self.total + (max(0.0, t_end - self.since) if self.since is not None else 0.0)
        return int(round(total / dt))
