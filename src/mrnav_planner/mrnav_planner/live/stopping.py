"""A smooth stop along the path a robot is on: the start of every re-planned reference.

From its speed ``v0`` at time ``t_s`` the robot slows along its current track with the planner's
raised-cosine ramp ``v(t) = v0 (1 + cos(pi t / t_r)) / 2`` (peak deceleration ``pi v0 / (2 t_r)``,
zero jerk at both ends) and covers ``v0 t_r / 2`` before it stands still. Position, heading and
speed at ``t_s`` are those of the track, so a controller taking the new reference over at ``t_s``
sees no jump. Plain numpy, no ROS; times in seconds, lengths in metres.
"""
from __future__ import annotations

import math

import numpy as np

from mrnav_planner.live.fleet_table import Track


def stop_along(track: Track, t_s: float, dt: float, ramp_time: float, rest_speed: float = 1e-4) -> Track:
    """The samples every ``dt`` [s] from ``t_s`` [s] of a smooth stop along ``track`` (at least one sample).

    Returns a track whose last sample is the point where the robot stands still; one sample when it
    already stands still at ``t_s`` (speed below ``rest_speed`` [m/s]).
    """
    v0 = float(np.hypot(*track.velocity(t_s, dt)))
    p0 = track.position(t_s)
    if v0 < rest_speed:
        return Track(np.array([t_s]), p0[None])
    # the track's geometry ahead of t_s, by arc length
    horizon = max(int(math.ceil((track.end - t_s) / dt)) + 2, 2)
    ahead = track.samples(t_s, dt, horizon)
    seg = np.hypot(*np.diff(ahead, axis=0).T)
    s_path = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(math.ceil(ramp_time / dt - 1e-9)), 1)
    tr = n * dt  # the ramp on the sample grid
    tt = np.arange(n + 1) * dt
    s = v0 * (0.5 * tt + tr / (2.0 * math.pi) * np.sin(math.pi * tt / tr))
    s = np.minimum(s, s_path[-1])
    xy = np.column_stack([np.interp(s, s_path, ahead[:, 0]), np.interp(s, s_path, ahead[:, 1])])
    return Track(t_s + np.arange(n + 1) * dt, xy)
