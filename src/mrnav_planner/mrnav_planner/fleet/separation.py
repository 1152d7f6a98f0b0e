"""The exact separation check of timed trajectories, pruned by the boxes of short time windows.

:func:`first_conflict` finds the earliest sample at which one robot's motion comes closer than a
distance to one of several others, exactly between samples (the relative position moves linearly
within a sample). The plain computation measures the distance of every sample interval of every
pair. Here each trajectory's samples are cut into time windows of ``WINDOW`` intervals, and the
bounding box of each window (samples ``c W .. c W + W``, the last one shared with the next window)
is computed once per trajectory array and kept with it. A window in which the two boxes lie farther
apart than the distance along x or y holds no interval the exact check could find (every relative
position in it lies beyond that side, and the plain check clears such an interval without measuring
it): only the intervals of the other windows are measured, with the very same arithmetic. The answer
is the plain computation's, sample for sample.

Plain numpy: no ROS. Positions in metres, times in samples.
"""
from __future__ import annotations

from typing import Optional, Sequence
import weakref

import numpy as np

from mrnav_sim.model.geometry import point_segment_distance

WINDOW = 32  # sample intervals per time window
BATCH = 200_000  # sample intervals measured per vectorised batch (a few MB)
_CACHE_PRUNE = 4096  # window boxes kept before the dead trajectories' are dropped (then twice the live ones)
_prune_at = _CACHE_PRUNE

# id(trajectory) -> (weak reference to it, its window size, its boxes), see window_boxes
_boxes: dict = {}


def window_boxes(t: np.ndarray, window: int = WINDOW) -> tuple:
    """(boxes, box): bounding boxes (n, 2, 2) [m] of ``t`` (L, 2) over samples ``c window .. c window +
    window`` (clamped at its last sample: it parks there), ``[c, 0]`` the lower corner, ``[c, 1]`` the
    upper, and the box (2, 2) of the whole trajectory. ``n`` windows reach the last sample
    (``ceil((L - 1) / window)``), every later window is the last sample alone.

    Computed once per array (kept with a weak reference to it, so its id stays its own)."""
    got = _boxes.get(id(t))
    if got is not None and got[0]() is t and got[1] == window:
        return got[2]
    count = len(t)
    n = max(-(-(count - 1) // window), 0)
    idx = np.minimum(np.arange(n * window + 1), count - 1)
    boxes = np.empty((n, 2, 2))
    whole = np.empty((2, 2))
    for axis in (0, 1):  # one coordinate at a time, contiguous (numpy reduces those much faster than (N, 2) columns)
        c = t[idx, axis]
        body = c[:-1].reshape(n, window)
        shared = c[window::window]  # each window's last sample (the next one's first)
        boxes[:, 0, axis] = np.minimum(body.min(axis=1), shared) if n else 0.0
        boxes[:, 1, axis] = np.maximum(body.max(axis=1), shared) if n else 0.0
        whole[0, axis], whole[1, axis] = c.min(), c.max()
    try:
        ref = weakref.ref(t)
    except TypeError:  # pragma: no cover - numpy arrays take weak references
        return boxes, whole
    global _prune_at
    if len(_boxes) >= _prune_at:  # drop the dead ones; next time at twice the live ones (amortised O(1))
        for key in [key for key, got in _boxes.items() if got[0]() is None]:
            del _boxes[key]
        _prune_at = max(_CACHE_PRUNE, 2 * len(_boxes))
    _boxes[id(t)] = (ref, window, (boxes, whole))
    return boxes, whole


def _padded(boxes: np.ndarray, last: np.ndarray, count: int) -> np.ndarray:
    """``boxes`` (n, 2, 2) cut or extended to ``count`` windows by the parked box of ``last`` (2,)."""
    if len(boxes) >= count:
        return boxes[:count]
    out = np.empty((count, 2, 2))
    out[:len(boxes)] = boxes
    out[len(boxes):] = last
    return out


def floats(t) -> np.ndarray:
    """``t`` as a float array: itself when it is one (``np.asarray`` makes a new view of an unpickled array,
    whose dtype is an equal but other object, and the window boxes are kept by the array's identity)."""
    return t if isinstance(t, np.ndarray) and t.dtype == np.float64 else np.asarray(t, dtype=float)


def first_conflict(xy: np.ndarray, others: Sequence[np.ndarray], distance: float) -> Optional[int]:
    """Earliest sample k at which ``xy`` (K, 2) comes closer than ``distance`` [m] to one of ``others``.

    Exact between samples: the relative position moves linearly within a sample (the conflict is
    reported at the sample that starts the offending interval); every robot is parked at its last
    sample after its end (a pair is checked up to the interval where both are parked). None when
    ``xy`` keeps clear of all of them at every instant.
    """
    xy = floats(xy)
    others = [floats(t) for t in others]
    if not others:
        return None
    w = WINDOW
    mine, (lo, hi) = window_boxes(xy, w)
    lo, hi = lo - distance, hi + distance
    # the others whose bounding box comes within ``distance`` of xy's
    got = [window_boxes(t, w) for t in others]
    whole = np.array([g[1] for g in got])  # (J, 2, 2)
    keep = np.flatnonzero(~(np.any(hi < whole[:, 0], axis=1) | np.any(whole[:, 1] < lo, axis=1))).tolist()
    if not keep:
        return None
    near, boxes = [others[j] for j in keep], [got[j][0] for j in keep]
    # an interval whose two ends lie beyond the same side of the square |x|, |y| <= distance (with 1e-9
    # to spare for rounding) keeps clear: only the others get the exact distance
    beyond = distance * (1.0 + 1e-9) + 1e-12
    length = np.array([len(t) for t in near])
    intervals = np.maximum(length, len(xy))  # of each pair, up to the one where both are parked
    count = int(-(-intervals.max() // w))
    a = _padded(mine, xy[-1], count)
    b = np.empty((len(near), count, 2, 2))  # theirs, each extended by its parked box
    for j, (bx, t) in enumerate(zip(boxes, near)):
        have = min(len(bx), count)
        b[j, :have] = bx[:have]
        b[j, have:] = t[-1]
    # windows in which the boxes lie beyond one side of each other: every relative position there does
    apart = np.any((a[None, :, 0] - b[:, :, 1] > beyond) | (a[None, :, 1] - b[:, :, 0] < -beyond), axis=-1)
    live = ~apart & (np.arange(count)[None, :] < (-(-intervals // w))[:, None])
    cj, cc = np.nonzero(live)
    if not len(cj):
        return None
    order = np.argsort(cc, kind="stable")  # earliest windows first
    cj, cc = cj[order], cc[order]
    offset = np.concatenate([[0], np.cumsum(length)[:-1]])
    every = np.concatenate(near)
    step = np.arange(w)
    per_batch = max(BATCH // w, 1)
    first = None
    for start in range(0, len(cj), per_batch):
        j, c = cj[start:start + per_batch], cc[start:start + per_batch]
        if first is not None and int(c[0]) * w > first:
            break  # later windows start after the conflict found
        k = c[:, None] * w + step  # (E, w) the intervals of each window
        ok = k < intervals[j][:, None]
        last = (length[j] - 1)[:, None]
        rel0 = xy[np.minimum(k, len(xy) - 1)] - every[offset[j][:, None] + np.minimum(k, last)]
        rel1 = xy[np.minimum(k + 1, len(xy) - 1)] - every[offset[j][:, None] + np.minimum(k + 1, last)]
        clear = ~ok
        for axis in (0, 1):
            clear |= (rel0[..., axis] > beyond) & (rel1[..., axis] > beyond)
            clear |= (rel0[..., axis] < -beyond) & (rel1[..., axis] < -beyond)
        test = ~clear
        if not test.any():
            continue
        d = point_segment_distance(np.zeros((int(test.sum()), 2)), rel0[test], rel1[test])
        bad = k[test][d < distance]
        if len(bad):
            kk = int(bad.min())
            first = kk if first is None else min(first, kk)
    return first
