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
import functools
import math
from typing import Optional, Sequence

import numpy as np
from scipy.spatial import cKDTree

from mrnav_planner.path.smoothing import Curve
from mrnav_planner.fleet.station_blocks import StationBlocks
from mrnav_planner.fleet.traffic import Traffic, as_traffic


CRUISE_GAP = 0.02  # a cap whose largest speed is at most this much below the nominal is a cruise (Stations)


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
    """The path cut into stations ``i ds`` (``xy`` (N, 2) [m], ``yaw`` (N,) [rad]) for ``levels`` speed steps.

    ``cap`` (arc lengths (G,) [m], speeds (G,) [m/s]), optional: a speed cap along the path (tight turns driven
    slower, :mod:`mrnav_planner.path.corner_speed`), its arc lengths measured on a curve ``cap_length`` [m] long
    (default: ``curve``'s; scaled to it). ``max_level`` (N,) int is then the fastest level at each station
    (at least 1), or None where the cap never binds. The cap holds the solo timing's cruise where it does not bind,
    a hair below ``speed``, so below the top level; ``cruise_top``: the top level is allowed there.
    """

    def __init__(self, curve: Curve, speed: float, dt: float, levels: int, cap: Optional[tuple] = None,
                 cap_length: Optional[float] = None, cruise_top: bool = False):
        self.levels = int(levels)
        self.speed, self.dt = float(speed), float(dt)  # [m/s], [s] (what the stations were cut for)
        ds = speed * dt / self.levels
        n = max(int(math.ceil(curve.length / ds - 1e-9)), 1) + 1
        self.ds = curve.length / (n - 1) if curve.length > 0 else ds
        self._curve = curve
        self.xy = curve.position(np.arange(n) * self.ds)
        self.max_level = None
        if cap is not None and curve.length > 0:
            along = np.arange(n) * self.ds * ((cap_length or curve.length) / curve.length)
            limit = np.interp(along, cap[0], cap[1])
            top = float(np.max(cap[1]))
            if cruise_top and speed * (1.0 - CRUISE_GAP) <= top < speed:
                # the cap's largest speed is its timing's cruise, where nothing is capped: a hair below ``speed``
                # (the solo timing's samples fit the path's length, path.timing.arc_length_profile), so below the
                # top level. With ``cruise_top`` the top level is allowed there, as along a path without a cap;
                # the capped stretches keep their cap
                limit = np.where(limit >= top * (1.0 - 1e-9), speed, limit)
            fastest = np.floor(limit / (self.ds / dt) + 1e-9)
            fastest = np.clip(fastest, 1, self.levels).astype(np.int64)
            if np.any(fastest < self.levels):
                self.max_level = fastest
        self.box = (self.xy.min(axis=0), self.xy.max(axis=0))  # bounding box (2,), (2,) [m]
        # the coarse stations (every ``levels``-th one) in blocks for the conflict queries: ``levels``
        # times fewer pairs, and most of them taken a block at a time
        self.stride = self.levels
        self.coarse = StationBlocks(self.xy[:: self.stride], self.stride * self.ds)

    @functools.cached_property
    def yaw(self) -> np.ndarray:
        """Headings (N,) [rad] at the stations (needed only for a timing found)."""
        return self._curve.heading(np.arange(len(self.xy)) * self.ds)

    @functools.cached_property
    def tree(self) -> cKDTree:
        """k-d tree over every station (needed only when another robot parks near the path)."""
        return cKDTree(self.xy)

    def __len__(self) -> int:
        return len(self.xy)


MAX_SWEEP_BYTES = 1 << 30
"""Most memory [bytes] one sweep's states may take (about: ``levels + 1`` bit sets a sample, each as long as the
stations reached so far) before it gives up with :class:`SweepTooLarge`. The states grow as 1/T^3 with the sample
time T (more samples, more stations a sample, more speed levels); the 100 m benchmark map's 117 m paths at T =
0.1 s take about a third of it, a swap at T = 0.005 s took more than 16 GB before this limit."""


class SweepTooLarge(RuntimeError):
    """A sweep's states outgrew :data:`MAX_SWEEP_BYTES`; the message says its figures and what to change."""


MAX_SPEED_LEVELS = 1000  # more speed levels than this are refused (SweepTooLarge): the sweep's code has a line each


def levels_for(speed: float, dt: float, max_acceleration: float) -> int:
    """Speed levels ``m`` so that one level change per sample stays within ``max_acceleration`` [m/s^2]; raises
    :class:`SweepTooLarge` for more than :data:`MAX_SPEED_LEVELS`."""
    m = max(1, int(math.ceil(speed / (max_acceleration * dt) - 1e-9)))
    if m > MAX_SPEED_LEVELS:
        raise SweepTooLarge(f"the fleet coordination's velocity tuning would need {m} speed levels (speed {speed:g} m/s "
                            f"/ (max_acceleration {max_acceleration:g} m/s^2 x sample time {dt:g} s)), more than "
                            f"{MAX_SPEED_LEVELS}: plan with a larger max_acceleration or a coarser sample_time")
    return m


class Conflicts:
    """The conflict intervals of one path, sorted by sample (see :func:`_conflicts`).

    Attributes
    ----------
    samples : (S,) int array
        The samples at which some interval exists, increasing.
    start : (S + 1,) int array
        The intervals of ``samples[s]`` are ``start[s]`` .. ``start[s + 1] - 1``.
    lo, hi : (M,) int arrays
        Stations ``lo .. hi`` (inclusive) are too close to robot ``who`` (M,) at that sample.
    """

    def __init__(self, samples: np.ndarray, start: np.ndarray, lo: np.ndarray, hi: np.ndarray, who: np.ndarray):
        self.samples, self.start, self.lo, self.hi, self.who = samples, start, lo, hi, who

    @classmethod
    def empty(cls) -> "Conflicts":
        none = np.zeros(0, np.int64)
        return cls(none, np.zeros(1, np.int64), none, none, none)

    def __len__(self) -> int:
        return len(self.samples)

    def at(self, s: int) -> tuple:
        """(lo, hi, who) arrays of the intervals of ``samples[s]``."""
        a, b = self.start[s], self.start[s + 1]
        return self.lo[a:b], self.hi[a:b], self.who[a:b]


def _conflicts(stations: Stations, others: "Traffic | Sequence[np.ndarray]", distance: float, horizon: int):
    """Per sample, the station intervals too close to some other robot.

    Returns
    -------
    moving : :class:`Conflicts`, the intervals of the samples where another robot is still moving
    parked : list of (from sample, stations array, blocker) for robots parked at their goals
    """
    traffic = as_traffic(others)
    lo = stations.box[0] - distance
    hi = stations.box[1] + distance
    parked = []
    near_box = np.flatnonzero(np.all((traffic.lasts >= lo) & (traffic.lasts <= hi), axis=1))
    if len(near_box):  # one query for all of them
        found = stations.tree.query_ball_point(traffic.lasts[near_box], distance)
        for j, idx in zip(near_box.tolist(), found):
            if len(idx):
                parked.append((int(traffic.ends[j]), np.asarray(idx, dtype=int), j))
    if traffic.tree is None:
        return Conflicts.empty(), parked
    # coarse station c stands for fine stations c q - q/2 .. c q + q/2; a fine station closer than
    # ``distance`` has a coarse one closer than distance + q/2 ds, so the expansion is conservative
    q = stations.stride
    reach = distance + 0.5 * q * stations.ds + 1e-9
    # the other robots' samples near the path (rows) and the coarse stations they are near (cols), one by
    # one and as whole segments of consecutive stations
    rows, cols, seg_rows, seg_lo, seg_hi = stations.coarse.near(traffic.tree, traffic.points, reach)
    pt = traffic.points
    npt = len(pt)
    cnt = np.bincount(rows, minlength=npt) + \
        np.bincount(seg_rows, weights=seg_hi - seg_lo + 1, minlength=npt).astype(np.int64)
    # the points that count: before the horizon, within the path's box grown by ``distance``
    near = np.flatnonzero(cnt)
    pn = pt[near]
    ok = (traffic.sample[near] < np.minimum(traffic.ends[traffic.robot[near]], horizon)) & \
        (pn[:, 0] >= lo[0]) & (pn[:, 0] <= hi[0]) & (pn[:, 1] >= lo[1]) & (pn[:, 1] <= hi[1])
    if not ok.any():
        return Conflicts.empty(), parked
    seen = np.zeros(npt, dtype=bool)
    seen[near[ok]] = True
    jj = traffic.robot
    # runs of consecutive coarse stations per point become one fine interval each; most points see
    # one run (count = max - min + 1), found without sorting; the others (the path passes them twice)
    # are sorted and cut into runs
    cmin = np.full(npt, np.iinfo(np.int64).max)
    cmax = np.full(npt, -1)
    np.minimum.at(cmin, rows, cols)
    np.minimum.at(cmin, seg_rows, seg_lo)
    np.maximum.at(cmax, rows, cols)
    np.maximum.at(cmax, seg_rows, seg_hi)
    simple = seen & (cnt == cmax - cmin + 1)
    r_one = np.flatnonzero(simple)
    c_lo, c_hi = cmin[r_one], cmax[r_one]
    split = seen & ~simple
    if split.any():
        one, whole = split[rows], split[seg_rows]
        length = (seg_hi - seg_lo + 1)[whole]
        offset = np.arange(int(length.sum())) - np.repeat(np.cumsum(length) - length, length)
        rs = np.concatenate([rows[one], np.repeat(seg_rows[whole], length)])
        cs = np.concatenate([cols[one], np.repeat(seg_lo[whole], length) + offset])
        order = np.lexsort((cs, rs))
        rs, cs = rs[order], cs[order]
        new_run = np.ones(len(rs), dtype=bool)
        new_run[1:] = (rs[1:] != rs[:-1]) | (cs[1:] != cs[:-1] + 1)
        first = np.flatnonzero(new_run)
        last = np.concatenate([first[1:], [len(rs)]]) - 1
        r_many = rs[first]
        r_run = np.concatenate([r_one, r_many])
        c_lo = np.concatenate([c_lo, cs[first]])
        c_hi = np.concatenate([c_hi, cs[last]])
        order = np.lexsort((c_lo, r_run))  # by point, then along the path
        r_run, c_lo, c_hi = r_run[order], c_lo[order], c_hi[order]
    else:
        r_run = r_one
    lo_run = np.maximum(c_lo * q - q // 2 - 1, 0)
    hi_run = np.minimum(c_hi * q + q // 2 + 1, len(stations) - 1)
    # a point stands for a run of ``count`` samples (a wait): its intervals repeat at each of them
    reps = traffic.count[r_run]
    base = np.repeat(np.arange(len(r_run)), reps)
    k_run = traffic.sample[r_run][base] + (np.arange(len(base)) - np.repeat(np.cumsum(reps) - reps, reps))
    keep = k_run < np.minimum(traffic.ends[jj[r_run[base]]], horizon)
    base, k_run = base[keep], k_run[keep]
    r_run, lo_run, hi_run = r_run[base], lo_run[base], hi_run[base]
    by_k = np.argsort(k_run, kind="stable")
    k_sorted = k_run[by_k]
    first = np.flatnonzero(np.concatenate([[True], k_sorted[1:] != k_sorted[:-1]])) if len(by_k) else \
        np.zeros(0, np.int64)
    return Conflicts(k_sorted[first], np.append(first, len(by_k)), lo_run[by_k], hi_run[by_k],
                     jj[r_run[by_k]]), parked


def _fast_profile(m: int, samples: int) -> np.ndarray:
    """Stations (samples + 1,) of the fastest start: one speed level up per sample, then ``m`` per sample."""
    lv = np.minimum(np.arange(samples + 1), m)
    return np.cumsum(lv)


@functools.lru_cache(maxsize=None)
def _samples_to_rest(m: int) -> list:
    """The fewest samples (ramp + 1,) that cover ``d = 0..ramp`` more stations and end at rest (moving at
    most one station in the last sample), from any speed, for ``m`` speed levels; ``ramp = m (m + 1) / 2``.

    Levels change by at most one a sample, so the last ``q`` samples move at most ``1, 2, .., q`` (at
    most ``m``) stations: ``T`` samples cover at most ``S(T) = sum min(q, m)``, ``q = 1..T``. Past the
    ramp down (``S(m) = ramp``) each ``m`` stations more cost one sample: ``d > ramp`` needs
    ``m + ceil((d - ramp) / m)`` samples (see :func:`tune`'s ``give_up``).
    """
    out, covered, q = [0], 0, 0
    for d in range(1, m * (m + 1) // 2 + 1):
        while covered < d:
            q += 1
            covered += min(q, m)
        out.append(q)
    return out


def tune(stations: Stations, others: "Traffic | Sequence[np.ndarray]", distance: float, max_samples: int,
         prefix: bool = True, give_up: bool = False, hold: int = 0) -> "Tuned | Blocked":
    """Earliest timing along ``stations`` keeping ``distance`` [m] from every trajectory of ``others``.

    Parameters
    ----------
    stations : Stations
    others : :class:`~mrnav_planner.fleet.traffic.Traffic` or sequence of (K_j, 2) arrays [m]
        Already-planned robots, sampled every T from t = 0, parked at their last sample afterwards
        (a Traffic, built once, serves many calls against the same robots).
    distance : float
        Required centre distance at the samples [m] (the caller adds the between-sample margin).
    max_samples : int
        Latest arrival considered (samples).
    prefix : bool
        Drive the stretch before the first station any other robot ever comes near at full speed and
        search only from shortly before it (the same earliest arrival: a wait before that station can
        as well be held just before it; long paths with a late conflict cost only their conflict zone).
    give_up : bool
        Return Blocked as soon as the goal can no longer be reached by ``max_samples`` even at full
        speed from the furthest station reached so far, slowing down one level a sample to arrive at
        rest (:func:`_samples_to_rest`), or at once when another robot comes near the
        goal at ``max_samples`` or later (for callers that only want a timing: the Blocked then tells
        where the robot was at that sample, not how far it would get).
    hold : int
        Read the timing back with speeds held steady (:func:`_steady`, looking this many samples ahead)
        instead of as fast as allowed at every sample: the same arrival, every state as feasible, but a
        robot following a slower one holds about its speed rather than speeding up and braking at the
        acceleration limit in turn. 0: as fast as allowed.

    The sweep also ends, with the Blocked it would end with at ``max_samples``, once no other robot
    moves or parks any more and the reachable states repeat (a robot waiting for ever).

    Returns
    -------
    Tuned, or Blocked (where the robot gets stuck and who blocks it).
    """
    n_all = len(stations)
    m = stations.levels
    horizon = max_samples + 1
    traffic = as_traffic(others)
    moving, parked = _conflicts(stations, traffic, distance, horizon)
    parked.sort(key=lambda p: p[0])
    for end, idx, j in parked:
        if np.any(idx == n_all - 1):
            return Blocked(tuple(stations.xy[-1]), j, end)
    # last sample at which the goal station is blocked: the whole motion, also beyond the horizon (the
    # robot parks at its goal for ever)
    goal_last = traffic.last_time_near(stations.xy[-1], distance)
    if give_up and goal_last >= horizon - 1:  # the goal is taken until the horizon: no timing at all
        return Blocked(tuple(stations.xy[0]), -1, 0)
    # the free prefix: stations below ``first_hit`` are never near another robot
    k0, p0, l0 = 0, 0, 0
    if prefix:
        capped = [] if stations.max_level is None else [int(np.argmax(stations.max_level < m))]
        first_hit = min(([int(moving.lo.min())] if len(moving.lo) else []) +
                        [int(idx.min()) for _, idx, _ in parked] + capped + [n_all - 1])
        room = first_hit - (m * (m + 1) + 2 * m)  # keep room to stop and start again before it
        if room > 0:
            fast = _fast_profile(m, int(room // max(m, 1)) + m + 1)
            k0 = int(np.searchsorted(fast, room, side="right")) - 1
            k0 = max(min(k0, horizon - 1), 0)
            p0, l0 = int(fast[k0]), min(k0, m)
    n = n_all - p0
    everything = (1 << n) - 1
    parked = [(end, idx[idx >= p0] - p0, j) for end, idx, j in parked]
    free_base = everything  # the stations no robot parked at its goal takes (bit i: station p0 + i)
    reach = [0] * (m + 1)  # reach[l] bit i: at station p0 + i, having moved l stations in the last sample
    reach[l0] = 1
    history = [reach]
    p_next = 0
    best_i, best_k, blocker = 0, k0, -1
    goal_bit = 1 << (n - 1)
    # the moving robots' intervals as plain lists, walked sample by sample; bit sets of one interval:
    # (1 << (hi + 1)) - (1 << lo) from station p0 on (nothing when it ends before p0), made only for the
    # samples the sweep reaches
    hit_k = moving.samples.tolist()
    ptr = int(np.searchsorted(moving.samples, k0, side="right"))
    first = int(moving.start[ptr]) if ptr < len(hit_k) else 0  # the intervals of the samples swept (none before)
    hit_start = (moving.start - first).tolist()  # into the lists from ``first`` on:
    hit_lo = np.maximum(moving.lo[first:] - p0, 0).tolist()
    hit_end = (moving.hi[first:] - (p0 - 1)).tolist()
    next_hit = hit_k[ptr] if ptr < len(hit_k) else -1
    settled = max(hit_k[-1] if hit_k else -1, goal_last)  # from then on only the parked robots change the free set
    forward = _steps(m)[0]
    if stations.max_level is not None:  # the levels allowed at each station (bit i: station p0 + i), level 0 always
        fastest = stations.max_level[p0:]
        allowed = [everything] + [_bits(np.flatnonzero(fastest >= lv), n) for lv in range(1, m + 1)]
        capped_forward = _steps(m)[2]
        forward = lambda reach, free: capped_forward(reach, free, allowed)  # noqa: E731
    if give_up:  # the fewest samples still needed to cover d stations and stop: see _samples_to_rest
        to_rest = _samples_to_rest(m)
        ramp = len(to_rest) - 1
    next_park = parked[0][0] if parked else horizon  # when the next robot parks at its goal
    stored = 0  # [bytes] about, the states kept for the read-back (see MAX_SWEEP_BYTES)
    for k in range(k0 + 1, horizon):
        if k >= next_park:
            while p_next < len(parked) and parked[p_next][0] <= k:
                free_base &= ~_bits(parked[p_next][1], n)
                p_next += 1
            next_park = parked[p_next][0] if p_next < len(parked) else horizon
        hit = None
        if k == next_hit:
            hit = ptr
            a, b = hit_start[ptr], hit_start[ptr + 1]
            taken = 0
            for lo_t, end_t in zip(hit_lo[a:b], hit_end[a:b]):
                if end_t > lo_t:
                    taken |= (1 << end_t) - (1 << lo_t)
            free = free_base ^ (free_base & taken)  # (cheaper than & ~taken: no negative ints)
            ptr += 1
            next_hit = hit_k[ptr] if ptr < len(hit_k) else -1
        else:
            free = free_base
        nxt = forward(reach, free)
        top = max(map(int.bit_length, nxt)) - 1
        if top < 0:
            union_before = 0
            for v in reach:
                union_before |= v
            i_far = max(union_before.bit_length() - 1, 0)
            if hit is not None:
                lo_h, hi_h, who = moving.at(hit)
                gap = np.maximum(lo_h - p0 - i_far, 0) + np.maximum(i_far - (hi_h - p0), 0)
                blocker = int(who[np.argmin(gap)])
            else:
                blocker = next((j for end, idx, j in parked if end <= k), -1)
            return Blocked(tuple(stations.xy[p0 + i_far]), blocker, k)
        steady = k > settled and p_next == len(parked) and nxt == reach
        reach = nxt
        history.append(reach)
        stored += (m + 1) * (36 + (top + 1) // 7) + 64  # (a CPython int: 28 bytes and 4 per 30 bits; the list)
        if stored > MAX_SWEEP_BYTES:
            raise SweepTooLarge(_too_large(stations, m, n, k - k0, horizon))
        if top > best_i:
            best_i, best_k = top, k
        if top == n - 1 and k > goal_last and (reach[0] | reach[1]) & goal_bit:
            idx = _read_back(history, k - k0, n, m, l0, hold)
            idx = np.concatenate([_fast_profile(m, k0)[:k0], p0 + idx]) if k0 else idx
            xy = stations.xy[idx]
            yaw = stations.yaw[idx]
            return Tuned(xy=xy, yaw=yaw, arrival=k, waited=int(np.count_nonzero(idx[1:] == idx[:-1])))
        if steady:  # the same states for ever: the goal is never reached
            break
        if give_up:
            d = n - 1 - top
            if k + (to_rest[d] if d <= ramp else m - (ramp - d) // m) > horizon - 1:
                return Blocked(tuple(stations.xy[p0 + best_i]), blocker, best_k)
    if parked:  # it waits for ever: the robot parked nearest ahead of where it gets to blocks it
        near = [p for p in parked if len(p[1])]
        if near:
            blocker = min(near, key=lambda p: int(np.min(np.abs(p[1] - best_i))))[2]
        else:
            blocker = parked[0][2]
    return Blocked(tuple(stations.xy[p0 + best_i]), blocker, best_k)


def _too_large(stations: Stations, m: int, n: int, swept: int, horizon: int) -> str:
    """What :class:`SweepTooLarge` says: the sweep's figures and what would make it smaller (its states grow as
    (length x levels / (speed x T))^2: with the square of the path's length and of the speed levels, and as 1/T^2 and
    more with the sample time T)."""
    length, dt = (n - 1) * stations.ds, stations.dt
    ways = ["a larger max_acceleration (fewer speed levels: the memory falls with their square)"]
    if dt < 0.1 - 1e-9:
        ways.append(f"a coarser sample_time than {dt:g} s (the paper's is 0.1 s)")
    if length > 100.0:
        ways.append("intermediate goals (a task list: the memory grows with the square of the path's length)")
    return (f"the fleet coordination's velocity tuning outgrew {MAX_SWEEP_BYTES / 2 ** 30:.3g} GiB after {swept} of up "
            f"to {horizon} samples ({m} speed levels, {n} stations {1000 * stations.ds:.3g} mm apart along {length:.1f} "
            f"m); plan with " + ", or ".join(ways))


def _bits(idx: np.ndarray, n: int) -> int:
    """The stations ``idx`` (< n) as an int bit set (bit i: station i)."""
    mask = np.zeros(n, dtype=bool)
    mask[idx] = True
    return int.from_bytes(np.packbits(mask, bitorder="little").tobytes(), "little")


@functools.lru_cache(maxsize=None)
def _steps(m: int) -> tuple:
    """The sweep's two steps for ``m`` speed levels, written out level by level (no per-level loop):

    ``forward(reach, free)``: the reachable sets (m + 1 int bit sets, bit i: station i) one sample
    later: level l at k-1 may go to l-1, l, l+1 at k, then moves l stations, onto ``free`` stations;
    ``backward(b, prev)``: the states of ``prev`` (the reachable sets at k-1) that lead into ``b`` at k;
    ``capped(reach, free, allowed)``: ``forward`` onto the stations of ``allowed[l]`` only at level l (a speed cap).
    """
    r = [f"r{lv}" for lv in range(m + 1)]
    # pair l: level l or l + 1 (``m`` >= 1, so there is at least one pair)
    pairs = [f"    p{lv} = r{lv} | r{lv + 1}" for lv in range(m)]
    mid = [f"(p{lv - 1} | p{lv})" for lv in range(1, m)]
    into = ["p0"] + mid + [f"p{m - 1}"]  # per level: from which levels one sample earlier
    forward = "\n".join(["def forward(reach, free):", f"    {', '.join(r)} = reach"] + pairs + [
        "    return [" + ", ".join(f"({src} << {lv}) & free" if lv else f"{src} & free"
                               for lv, src in enumerate(into)) + "]"])
    # with a speed cap: level l only onto the stations of allowed[l]
    capped = "\n".join(["def capped(reach, free, allowed):", f"    {', '.join(r)} = reach"] + pairs + [
        "    return [" + ", ".join(f"({src} << {lv}) & free & allowed[{lv}]" if lv else f"{src} & free"
                               for lv, src in enumerate(into)) + "]"])
    backward = "\n".join(["def backward(b, prev):", f"    {', '.join(f'b{lv}' for lv in range(m + 1))} = b",
                          f"    {', '.join(r)} = {', '.join(f'b{lv} >> {lv}' for lv in range(m + 1))}"] + pairs + [
        "    return [" + ", ".join(f"{src} & prev[{lv}]" for lv, src in enumerate(into)) + "]"])
    space: dict = {}
    exec(compile(forward + "\n" + backward + "\n" + capped, f"<velocity tuning steps, {m} levels>", "exec"), space)
    return space["forward"], space["backward"], space["capped"]


def _read_back(history: list, k_end: int, n: int, m: int, l0: int, hold: int = 0) -> np.ndarray:
    """Stations (k_end + 1,) of one sequence from station 0 at level ``l0`` to the goal at sample ``k_end``
    (samples counted from the history's start): as fast as allowed, so the robot drives up to where it
    must give way and waits there (not at its start); with ``hold`` > 0 that sequence then evened out
    (:func:`_steady`, looking ``hold`` samples ahead).

    ``history[k][l]`` is the reachable set of level ``l`` at sample k as an integer bit set (bit i:
    station i). A backward sweep keeps the reachable states from which the goal is still reached at
    ``k_end``; a forward pass then takes, at every sample, the highest speed level that stays in
    that set.
    """
    goal_bit = 1 << (n - 1)
    b = [0] * (m + 1)
    for lv in range(min(m, 1) + 1):
        b[lv] = history[k_end][lv] & goal_bit
    alive = [None] * (k_end + 1)
    alive[k_end] = b
    backward = _steps(m)[1]
    for k in range(k_end, 0, -1):
        b = backward(b, history[k - 1])
        alive[k - 1] = b
    if not b[l0] & 1:  # pragma: no cover - the forward sweep guarantees it
        raise RuntimeError("velocity tuning read-back lost its path")
    idx = np.empty(k_end + 1, dtype=int)
    lv, i = l0, 0
    idx[0] = 0
    for k in range(1, k_end + 1):
        here = alive[k]
        for cand in (lv + 1, lv, lv - 1):
            if 0 <= cand <= m and i + cand < n and (here[cand] >> (i + cand)) & 1:
                lv, i = cand, i + cand
                break
        else:  # pragma: no cover
            raise RuntimeError("velocity tuning read-back lost its path")
        idx[k] = i
    return _steady(alive, idx, n, m, l0, hold) if hold > 0 else idx


def _steady(alive: list, fast: np.ndarray, n: int, m: int, l0: int, window: int) -> np.ndarray:
    """Stations (K + 1,) from station 0 at level ``l0`` to the goal at sample K, through the states of ``alive``
    (``alive[k][l]``: the int bit set of the stations from which, at level ``l`` at sample k, the goal is still
    reached at K) like the fastest sequence ``fast`` (K + 1,), but with its speed held steady: at every sample
    the level (one up, the same, one down) nearest the mean speed that would bring the robot to where ``fast``
    is ``window`` samples later, the same level on a tie. Every state taken is alive, so the sequence is as
    feasible as ``fast`` and arrives with it; a robot behind a slower one then keeps about its speed (two
    neighbouring levels in turn) where ``fast`` catches it up at full acceleration and brakes again."""
    k_end = len(fast) - 1
    idx = np.empty(k_end + 1, dtype=int)
    lv, i = l0, 0
    idx[0] = 0
    for k in range(1, k_end + 1):
        here = alive[k]
        ahead = min(k - 1 + window, k_end)
        want = (int(fast[ahead]) - i) / (ahead - k + 1)
        best = -1
        for cand in (lv, lv + 1, lv - 1):  # (the same level first: kept on a tie)
            if 0 <= cand <= m and i + cand < n and (here[cand] >> (i + cand)) & 1 and \
                    (best < 0 or abs(cand - want) < abs(best - want) - 1e-9):
                best = cand
        if best < 0:  # pragma: no cover - a state alive at k - 1 leads into one alive at k
            raise RuntimeError("velocity tuning read-back lost its path")
        lv, i = best, i + best
        idx[k] = i
    return idx
