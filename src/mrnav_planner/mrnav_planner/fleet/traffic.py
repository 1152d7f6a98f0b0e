"""The timed positions of robots already planned, indexed once for many conflict queries.

Velocity tuning asks, for every path it tries, which samples of which other robot come near which
stretch of that path. Placing one robot tries several paths (its first choice, detours) against the
same robots; :class:`Traffic` stacks their samples and builds one k-d tree over them, so each
query costs the pairs that are near instead of a pass over every other robot's samples.

Plain numpy and scipy: no ROS. Positions in metres, times in samples of T.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from mrnav_planner.fleet.separation import floats


class Traffic:
    """Other robots' trajectories (each (K_j, 2) [m], sampled every T from t = 0, parked at its last sample).

    Attributes
    ----------
    trajectories : list of (K_j, 2) arrays
    points : (N, 2) array [m]
        Every sample but the last of every trajectory (the moving part), robot by robot, in time order,
        a run of equal consecutive samples (a wait) stored once.
    sample, robot : (N,) int arrays
        First sample index of each point's run and robot index (into ``trajectories``).
    count : (N,) int array
        Samples in each point's run (the robot stands there at samples ``sample`` .. ``sample + count - 1``).
    ends : (J,) int array
        Last sample index of each trajectory (from then on it is parked at ``lasts``).
    lasts : (J, 2) array [m]
        Where each robot parks.
    tree : cKDTree over ``points`` (None without points).
    """

    def __init__(self, trajectories: Sequence[np.ndarray]):
        self.trajectories = [floats(t) for t in trajectories]  # (the arrays themselves: caches key on them)
        self.ends = np.array([len(t) - 1 for t in self.trajectories], dtype=np.int64)
        self.lasts = np.array([t[-1] for t in self.trajectories]).reshape(-1, 2)
        # every sample but the last of every trajectory, robot by robot, in one array
        size = np.maximum(self.ends, 0)
        every = np.concatenate([t[:-1] for t in self.trajectories] + [np.zeros((0, 2))])
        robot = np.repeat(np.arange(len(size), dtype=np.int64), size)
        sample = np.arange(len(every), dtype=np.int64) - np.repeat(np.cumsum(size) - size, size)
        # a point starts a run unless it is its robot's previous sample again
        new = np.ones(len(every), dtype=bool)
        new[1:] = (every[1:, 0] != every[:-1, 0]) | (every[1:, 1] != every[:-1, 1]) | (robot[1:] != robot[:-1])
        first = np.flatnonzero(new)
        self.points = every[first]
        self.sample = sample[first]
        self.robot = robot[first]
        self.count = np.diff(np.append(first, len(every))).astype(np.int64)
        # unbalanced, uncompacted: about twice as fast to build and no slower to query (the same answers)
        self.tree = cKDTree(self.points, balanced_tree=False, compact_nodes=False) if len(self.points) else None

    def __len__(self) -> int:
        return len(self.trajectories)

    def __iter__(self):
        return iter(self.trajectories)

    def last_time_near(self, point: np.ndarray, distance: float) -> int:
        """Last sample at which a moving robot is closer than ``distance`` [m] to ``point`` (2,); -1 if never."""
        if self.tree is None:
            return -1
        idx = np.asarray(self.tree.query_ball_point(point, distance), dtype=np.int64)
        if not len(idx):
            return -1
        idx = idx[np.hypot(*(self.points[idx] - point).T) < distance]
        return int((self.sample[idx] + self.count[idx]).max()) - 1 if len(idx) else -1


def as_traffic(others: "Traffic | Sequence[np.ndarray]") -> Traffic:
    """``others`` as a :class:`Traffic` (built once here when given as a list of trajectories)."""
    return others if isinstance(others, Traffic) else Traffic(others)
