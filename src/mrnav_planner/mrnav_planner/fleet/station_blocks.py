"""Which stations of a path lie within a distance of many points, found block by block.

Velocity tuning needs, for every sample of every other robot near a path, the stations of the path
within ``reach`` of it. Enumerating those (point, station) pairs in a k-d tree costs one pair per
station, about ``2 reach / spacing`` of them per point. :class:`StationBlocks` groups consecutive
stations into blocks of about 0.1 m: a block whose farthest station is within ``reach`` of a point
is taken whole (one segment), and only the blocks straddling the circle of radius ``reach`` are
checked station by station, with the very test the k-d tree applies (squared distance at most
``reach ** 2``). The result is the same set of pairs, at a fraction of the cost.

Plain numpy and scipy: no ROS. Positions in metres.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

BLOCK_LENGTH = 0.1  # [m] about the length of path one block covers
MAX_WIDTH = 32  # stations per block at most (the per-station check of a straddling block is (width,) wide)


class StationBlocks:
    """Stations ``xy`` (S, 2) [m], ``spacing`` [m] apart along the path, cut into blocks of ``width`` stations.

    Attributes
    ----------
    start, end : (B,) int arrays
        First and last station of each block.
    half : (B,) array [m]
        Largest distance from a block's centre station to its other stations.
    tree : cKDTree over the blocks' centre stations.
    """

    def __init__(self, xy: np.ndarray, spacing: float):
        self.xy = np.asarray(xy, dtype=float)
        count = len(self.xy)
        self.width = int(np.clip(BLOCK_LENGTH // max(spacing, 1e-12), 2, MAX_WIDTH))
        self.start = np.arange(0, count, self.width)
        self.end = np.minimum(self.start + self.width, count) - 1
        centre = np.minimum(self.start + self.width // 2, self.end)
        members, valid = self._members(np.arange(len(self.start)))
        d = np.hypot(*(self.xy[members] - self.xy[centre][:, None, :]).transpose(2, 0, 1))
        self.half = np.where(valid, d, 0.0).max(axis=1)
        self.grow = float(self.half.max()) + 1e-9
        self.tree = cKDTree(self.xy[centre])

    def _members(self, blocks: np.ndarray) -> tuple:
        """Stations (E, width) of ``blocks`` (E,) (clipped at the last station) and which are in the block."""
        idx = self.start[blocks][:, None] + np.arange(self.width)
        valid = idx <= self.end[blocks][:, None]
        return np.minimum(idx, len(self.xy) - 1), valid

    def near(self, tree: cKDTree, points: np.ndarray, reach: float) -> tuple:
        """The (point, station) pairs closer than ``reach`` [m] (squared distance <= reach ** 2).

        Parameters
        ----------
        tree : cKDTree over ``points`` (P, 2) [m]
        reach : float [m]

        Returns
        -------
        rows, cols : (E,) int arrays
            Point and station of the pairs found one by one (in the blocks straddling ``reach``).
        seg_rows, seg_lo, seg_hi : (G,) int arrays
            Point and first and last station of the blocks wholly within ``reach`` of it.
        """
        pairs = self.tree.sparse_distance_matrix(tree, reach + self.grow, output_type="ndarray")
        b, p = pairs["i"], pairs["j"]
        # wholly inside, with 1 nm to spare so that rounding cannot matter
        whole = pairs["v"] + self.half[b] <= reach - 1e-9
        seg_b = b[whole]
        seg_rows, seg_lo, seg_hi = p[whole], self.start[seg_b], self.end[seg_b]
        b, p = b[~whole], p[~whole]
        idx, valid = self._members(b)
        dx = self.xy[idx, 0] - points[p, 0][:, None]
        dy = self.xy[idx, 1] - points[p, 1][:, None]
        r, c = np.nonzero(valid & (dx * dx + dy * dy <= reach * reach))
        return p[r], idx[r, c], seg_rows, seg_lo, seg_hi
