"""Velocity tuning along one fixed path: the earliest timing that keeps clear of robots already planned.

The robot's path is a :class:`mrnav_planner.path.smoothing.Curve`; it is cut into
``N`` stations ``s_i = i ds``. Time runs in samples ``k T``. The robot's state
is ``(l, i)``: it is at station ``i`` and moved ``l`` stations in the last
sample, i.e. its speed is ``l ds / T`` with ``l = 0..m`` and ``m ds / T`` the
nominal speed. From one sample to the next ``l`` changes by at most one level,
so the acceleration never exceeds ``ds / T^2`` (``m`` is chosen from the
acceleration limit). A wait is ``l = 0`` held for several samples (repeated
samples in the reference), anywhere along the path.

The search is a breadth-first sweep over time of the boolean reachable set
(vectorised over stations and levels): a state is kept only if the robot's
centre at that station is at least ``distance`` from every already-planned
robot at that sample (checked at the samples with a margin that covers the
motion between samples; the caller re-checks exactly). The first sample at
which the goal is reached at rest (``l <= 1``) and stays free for ever after
(the other robots park at their goals) gives the earliest arrival; the
stations are read back from the stored reachable sets.

This module knows nothing of ROS; arrays are numpy, lengths in metres, times in
samples of ``T`` seconds.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from scipy.spatial import cKDTree

from mrnav_planner.path.smoothing import Curve


@dataclass(frozen=True)
class Tuned:
    """A timed path: ``xy`` (K+1, 2) [m] and ``yaw`` (K+1,) [rad] at samples 0..K (waits repeat samples).

    ``arrival`` is K (samples), ``waited`` the number of samples spent at rest before arrival.
    """

    xy: np.ndarray
    yaw: np.ndarray
    arrival: int
    waited: int


@dataclass(frozen=True)
class Blocked:
    """Why no timing exists: the robot gets no further than ``station_xy`` [m]; ``blocker`` indexes ``others``."""

    station_xy: tuple
    blocker: int
    sample: int


class Stations:
    """The path cut into stations ``i ds`` (``xy`` (N, 2) [m], ``yaw`` (N,) [rad]) for ``levels`` speed steps."""

    def __init__(self, curve: Curve, speed: float, dt: float, levels: int):
        self.levels = int(levels)
        ds = speed * dt / self.levels
        n = max(int(math.ceil(curve.length / ds - 1e-9)), 1) + 1
        self.ds = curve.length / (n - 1) if curve.length > 0 else ds
        s = np.arange(n) * self.ds
        self.xy = curve.position(s)
        self.yaw = curve.heading(s)
        # a coarse tree (every ``levels``-th station) for the conflict queries: ``levels`` times fewer pairs
        self.stride = self.levels
        self.coarse = cKDTree(self.xy[:: self.stride])
        self.tree = cKDTree(self.xy)

    def __len__(self) -> int:
        return len(self.xy)


def levels_for(speed: float, dt: float, max_acceleration: float) -> int:
    """Speed levels ``m`` so that one level change per sample stays within ``max_acceleration`` [m/s^2]."""
    return max(1, int(math.ceil(speed / (max_acceleration * dt) - 1e-9)))


def _conflicts(stations: Stations, others: Sequence[np.ndarray], distance: float, horizon: int):
    """Per sample, the stations too close to some other robot.

    Returns
    -------
    moving : dict k -> (stations (M,), blockers (M,)) for samples where another robot is still moving
    parked : list of (from sample, stations array, blocker) for robots parked at their goals
    """
    lo = stations.xy.min(axis=0) - distance
    hi = stations.xy.max(axis=0) + distance
    pts, ks, js = [], [], []
    parked = []
    for j, traj in enumerate(others):
        end = len(traj) - 1
        last = traj[-1]
        if np.all(last >= lo) and np.all(last <= hi):
            idx = np.asarray(stations.tree.query_ball_point(last, distance), dtype=int)
            if len(idx):
                parked.append((end, idx, j))
        seg = traj[: min(end, horizon)]
        inside = np.all((seg >= lo) & (seg <= hi), axis=1)
        if inside.any():
            k = np.flatnonzero(inside)
            pts.append(seg[k])
            ks.append(k)
            js.append(np.full(len(k), j))
    moving: dict = {}
    if pts:
        p = np.vstack(pts)
        kk = np.concatenate(ks)
        jj = np.concatenate(js)
        # coarse station c stands for fine stations c q - q/2 .. c q + q/2; a fine station closer than
        # ``distance`` has a coarse one closer than distance + q/2 ds, so the expansion is conservative
        q = stations.stride
        pairs = cKDTree(p).sparse_distance_matrix(stations.coarse, distance + 0.5 * q * stations.ds + 1e-9,
                                                  output_type="ndarray")
        if len(pairs):
            half = np.arange(-(q // 2) - 1, q // 2 + 2)
            rows = np.repeat(pairs["i"], len(half))
            cols = (pairs["j"][:, None] * q + half[None, :]).ravel()
            keep = (cols >= 0) & (cols < len(stations))
            rows, cols = rows[keep], cols[keep]
            order = np.argsort(kk[rows], kind="stable")
            rows, cols = rows[order], cols[order]
            k_of = kk[rows]
            cut = np.flatnonzero(np.diff(k_of)) + 1
            for r, c in zip(np.split(rows, cut), np.split(cols, cut)):
                moving[int(kk[r[0]])] = (c, jj[r])
    return moving, parked


def tune(stations: Stations, others: Sequence[np.ndarray], distance: float, max_samples: int) -> "Tuned | Blocked":
    """Earliest timing along ``stations`` keeping ``distance`` [m] from every trajectory of ``others``.

    Parameters
    ----------
    stations : Stations
    others : sequence of (K_j, 2) arrays [m]
        Already-planned robots, sampled every T from t = 0, parked at their last sample afterwards.
    distance : float
        Required centre distance at the samples [m] (the caller adds the between-sample margin).
    max_samples : int
        Latest arrival considered (samples).

    Returns
    -------
    Tuned, or Blocked (where the robot gets stuck and who blocks it).
    """
    n = len(stations)
    m = stations.levels
    horizon = max_samples + 1
    moving, parked = _conflicts(stations, others, distance, horizon)
    static = np.zeros(n, dtype=bool)
    parked.sort(key=lambda p: p[0])
    goal_last = -1  # last sample at which the goal station is blocked
    for end, idx, j in parked:
        if idx[-1] == n - 1 or np.any(idx == n - 1):
            return Blocked(tuple(stations.xy[-1]), j, end)
    goal = stations.xy[-1]
    for traj in others:  # the whole motion, also beyond the horizon: the robot parks at its goal for ever
        close = np.flatnonzero(np.hypot(*(traj[:-1] - goal).T) < distance)
        if len(close):
            goal_last = max(goal_last, int(close[-1]))
    reach = np.zeros((m + 1, n), dtype=bool)
    reach[0, 0] = True
    history = [np.packbits(reach, axis=1)]
    p_next = 0
    best_i, best_k, blocker = 0, 0, -1
    for k in range(1, horizon):
        while p_next < len(parked) and parked[p_next][0] <= k:
            static[parked[p_next][1]] = True
            p_next += 1
        src = reach.copy()
        src[1:] |= reach[:-1]
        src[:-1] |= reach[1:]
        nxt = np.zeros_like(reach)
        nxt[0] = src[0]
        for lv in range(1, m + 1):
            nxt[lv, lv:] = src[lv, : n - lv]
        free = ~static
        hit = moving.get(k)
        if hit is not None:
            free = free.copy()
            free[hit[0]] = False
        nxt &= free[None, :]
        if not nxt.any():
            cols = np.flatnonzero(reach.any(axis=0))
            i_far = int(cols.max()) if len(cols) else 0
            if hit is not None and len(hit[0]):
                blocker = int(hit[1][np.argmin(np.abs(hit[0] - i_far))])
            else:
                blocker = next((j for end, idx, j in parked if end <= k), -1)
            return Blocked(tuple(stations.xy[i_far]), blocker, k)
        reach = nxt
        history.append(np.packbits(reach, axis=1))
        cols = np.flatnonzero(reach.any(axis=0))
        if cols[-1] > best_i:
            best_i, best_k = int(cols[-1]), k
        if k > goal_last and (reach[0, n - 1] or (m >= 1 and reach[1, n - 1])):
            return _read_back(stations, history, k, n, m)
    if parked:  # it waits for ever: the robot parked nearest ahead of where it gets to blocks it
        blocker = min(parked, key=lambda p: int(np.min(np.abs(p[1] - best_i))))[2]
    return Blocked(tuple(stations.xy[best_i]), blocker, best_k)


def _read_back(stations: Stations, history: list, k_end: int, n: int, m: int) -> Tuned:
    """Stations of one sequence from the start to the goal at sample ``k_end``: as fast as allowed, so
    the robot drives up to where it must give way and waits there (not at its start).

    A backward sweep keeps the reachable states from which the goal is still reached at ``k_end``;
    a forward pass then takes, at every sample, the highest speed level that stays in that set.
    """
    alive = [None] * (k_end + 1)
    last = np.unpackbits(history[k_end], axis=1, count=n).astype(bool)
    goal = np.zeros_like(last)
    goal[:2, n - 1] = last[:2, n - 1]
    alive[k_end] = goal
    for k in range(k_end, 0, -1):
        b = alive[k]
        pred = np.zeros_like(b)  # pred[l', i] = b[l', i + l']: states that lead into b with level l'
        pred[0] = b[0]
        for lv in range(1, m + 1):
            pred[lv, : n - lv] = b[lv, lv:]
        src = pred.copy()  # level l at k-1 may go to l-1, l, l+1 at k
        src[1:] |= pred[:-1]
        src[:-1] |= pred[1:]
        alive[k - 1] = src & np.unpackbits(history[k - 1], axis=1, count=n).astype(bool)
    if not alive[0][0, 0]:  # pragma: no cover - the forward sweep guarantees it
        raise RuntimeError("velocity tuning read-back lost its path")
    idx = np.empty(k_end + 1, dtype=int)
    lv, i = 0, 0
    idx[0] = 0
    for k in range(1, k_end + 1):
        for cand in (lv + 1, lv, lv - 1):
            if 0 <= cand <= m and i + cand < n and alive[k][cand, i + cand]:
                lv, i = cand, i + cand
                break
        else:  # pragma: no cover
            raise RuntimeError("velocity tuning read-back lost its path")
        idx[k] = i
    xy = stations.xy[idx]
    yaw = stations.yaw[idx]
    waited = int(np.sum(np.diff(idx) == 0))
    return Tuned(xy=xy, yaw=yaw, arrival=k_end, waited=waited)
