"""The fleet's current timed plans as a table: where each robot is meant to be at any time.

A :class:`Track` is one robot's timed reference (stamps [s], positions [m]); before its first stamp
the robot stands at the first position, after its last stamp it stands parked at the last one. A
stopped robot (watchdog, controller fault) is a static disc at the pose where it stopped. Plain
numpy, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class Track:
    """A timed reference: ``t`` (K,) [s] strictly increasing, ``xy`` (K, 2) [m] in the map frame, and the
    headings ``yaw`` (K,) [rad] of the published plan where known (None: chord headings are used)."""

    t: np.ndarray
    xy: np.ndarray
    yaw: Optional[np.ndarray] = None

    def position(self, t: float) -> np.ndarray:
        """(2,) [m] at time ``t`` [s] (linear between samples, held before the start and after the end)."""
        return np.array([np.interp(t, self.t, self.xy[:, 0]), np.interp(t, self.t, self.xy[:, 1])])

    def samples(self, t0: float, dt: float, count: int) -> np.ndarray:
        """Positions (count, 2) [m] at ``t0 + k dt``, k = 0..count-1."""
        tt = t0 + np.arange(count) * dt
        return np.column_stack([np.interp(tt, self.t, self.xy[:, 0]), np.interp(tt, self.t, self.xy[:, 1])])

    def velocity(self, t: float, dt: float) -> np.ndarray:
        """(2,) [m/s]: the reference's motion over the sample [t, t + dt]."""
        return (self.position(t + dt) - self.position(t)) / dt

    @property
    def end(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    def since(self, t: float) -> "Track":
        """The samples from the last one at or before ``t`` [s] on (all of them when ``t`` is before the first): the
        track as it matters from ``t`` on, without its past."""
        first = max(int(np.searchsorted(self.t, t + 1e-9, side="right")) - 1, 0)
        if first == 0:
            return self
        return Track(self.t[first:].copy(), self.xy[first:].copy(), None if self.yaw is None else self.yaw[first:].copy())

    def until(self, t: float) -> "Track":
        """The samples with stamps before ``t`` [s] (at least the first one)."""
        keep = max(int(np.searchsorted(self.t, t - 1e-9)), 1)
        return Track(self.t[:keep].copy(), self.xy[:keep].copy(), None if self.yaw is None else self.yaw[:keep].copy())

    def then(self, other: "Track") -> "Track":
        """This track up to ``other``'s first stamp, followed by ``other`` (headings: this track's where known,
        ``other``'s chord headings after)."""
        head = self.until(float(other.t[0]))
        if head.t[-1] >= other.t[0] - 1e-9:
            head = Track(head.t[:0], head.xy[:0], None if head.yaw is None else head.yaw[:0])
        xy = np.vstack([head.xy, other.xy])
        yaw = None
        if head.yaw is not None:
            tail = other.yaw if other.yaw is not None else chord_headings(xy)[len(head.t):]
            yaw = np.concatenate([head.yaw, tail])
        return Track(np.concatenate([head.t, other.t]), xy, yaw)


def chord_headings(xy: np.ndarray, initial: Optional[float] = None) -> np.ndarray:
    """Headings (K,) [rad] of the chords into each sample of ``xy`` (K, 2) [m]; at rest the previous one is kept,
    sample 0 takes ``initial`` (None: the first chord's)."""
    d = np.diff(xy, axis=0)
    moving = np.hypot(d[:, 0], d[:, 1]) > 1e-12
    out = np.zeros(len(xy))
    ang = np.arctan2(d[:, 1], d[:, 0])
    first = initial if initial is not None else (float(ang[np.argmax(moving)]) if moving.any() else 0.0)
    out[0] = first
    for k in range(1, len(xy)):
        out[k] = ang[k - 1] if moving[k - 1] else out[k - 1]
    return out


def parked_track(xy, t: float, yaw: Optional[float] = None) -> Track:
    """A robot standing still at ``xy`` (2,) [m] from ``t`` [s] on (facing ``yaw`` [rad] where given)."""
    p = np.asarray(xy, dtype=float)[:2]
    return Track(np.array([t]), p[None].copy(), None if yaw is None else np.array([float(yaw)]))


@dataclass
class FleetTable:
    """Every robot's current track and which robots are stopped (static obstacles where they stand)."""

    tracks: dict = field(default_factory=dict)
    stopped: dict = field(default_factory=dict)  # name -> (x, y) [m] where it stopped

    def others(self, robot: str) -> list:
        return [n for n in self.tracks if n != robot]

    def trajectories(self, robot: str, t0: float, dt: float, horizon: int) -> tuple[list, list]:
        """(names, positions (H, 2) [m] every ``dt`` from ``t0``) of every robot but ``robot``; a stopped robot
        is one sample (parked for ever), a moving one is sampled until its track ends, then parked."""
        names, out = [], []
        for n in self.others(robot):
            if n in self.stopped:
                out.append(np.asarray(self.stopped[n], dtype=float)[None, :2])
            else:
                tr = self.tracks[n]
                count = max(int(math.ceil((tr.end - t0) / dt - 1e-9)) + 1, 1)
                out.append(tr.samples(t0, dt, min(count, horizon)))
            names.append(n)
        return names, out

    def stop(self, robot: str, where, t: float) -> Track:
        """Robot ``robot`` is stopped at ``where`` (x, y) [m] from ``t`` [s] on: a static obstacle for the others
        (never planned while stopped). Returns its track before the stop."""
        before = self.tracks[robot]
        self.stopped[robot] = tuple(float(v) for v in np.asarray(where, dtype=float)[:2])
        self.tracks[robot] = parked_track(where, t)
        return before

    def release(self, robot: str, pose, t: float) -> None:
        """Robot ``robot`` is plannable again (a replacement controller): standing at its actual ``pose``
        (x, y, yaw) [m, m, rad], as the simulator reports it, from ``t`` [s] on; no longer a static obstacle."""
        pose = np.asarray(pose, dtype=float)
        self.stopped.pop(robot, None)
        self.tracks[robot] = parked_track(pose[:2], t, float(pose[2]) if len(pose) > 2 else None)

    def parked_at(self, robot: Optional[str] = None) -> dict:
        """Where every robot but ``robot`` will stand still: where it stopped, or its track's end [m]."""
        out = {}
        for n, tr in self.tracks.items():
            if n != robot:
                out[n] = tuple(self.stopped.get(n, tr.xy[-1]))[:2]
        return out

    def near(self, robot: str, point, distance: float, t0: float, dt: float) -> bool:
        """True when robot ``robot``'s track from ``t0`` comes closer than ``distance`` [m] to ``point``."""
        tr = self.tracks[robot]
        count = max(int(math.ceil((tr.end - t0) / dt - 1e-9)) + 2, 2)
        xy = tr.samples(t0, dt, count)
        from mrnav_sim.model.geometry import point_segment_distance

        p = np.broadcast_to(np.asarray(point, dtype=float)[:2], (count - 1, 2))
        return bool(np.min(point_segment_distance(p, xy[:-1], xy[1:])) < distance)
