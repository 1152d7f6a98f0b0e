"""Per-robot time series of a run, joined on the simulation step, and their CSV form (pure, no ROS)."""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CSV_COLUMNS = ["t", "x_ref", "y_ref", "yaw_ref", "x", "y", "yaw", "v_left_cmd", "v_right_cmd",
               "ex", "ey", "eyaw", "ex_map", "ey_map", "eyaw_map"]
"""Columns of ``<robot>.csv``: time [s], reference pose [m, m, rad], actual pose [m, m, rad], wheel commands
[m/s], errors per Eq. 6 in the robot frame [m, m, rad] and in the map frame [m, m, rad]. Empty where absent."""


@dataclass
class RobotLog:
    """One robot's samples, one row per simulation step k (time k*T). NaN where nothing was received.

    Attributes
    ----------
    t : (K,) [s]
    pose : (K, 3) actual pose from odometry [m, m, rad]
    cmd : (K, 2) wheel command answering that odometry sample [m/s]
    ref : (K, 3) reference pose the controller compared against [m, m, rad]
    err_robot : (K, 3) Eq. 6 error in the robot frame [m, m, rad]
    err_map : (K, 3) error in the map frame, reference minus robot [m, m, rad]
    """

    name: str
    t: np.ndarray
    pose: np.ndarray
    cmd: np.ndarray
    ref: np.ndarray
    err_robot: np.ndarray
    err_map: np.ndarray

    @classmethod
    def from_samples(cls, name: str, dt: float, odom: dict[int, tuple], cmd: dict[int, tuple],
                     err: dict[int, tuple]) -> "RobotLog":
        """Join per-step dictionaries ``{step: values}`` into aligned arrays over the steps seen in odometry."""
        steps = sorted(odom)
        k = len(steps)

        def table(src: dict[int, tuple], width: int, cols: slice = slice(None)) -> np.ndarray:
            out = np.full((k, width), np.nan)
            for row, s in enumerate(steps):
                if s in src:
                    out[row] = np.asarray(src[s], dtype=float)[cols]
            return out

        errs = table(err, 9)
        return cls(name=name, t=np.asarray(steps, dtype=float) * dt, pose=table(odom, 3), cmd=table(cmd, 2),
                   ref=errs[:, 6:9], err_robot=errs[:, 0:3], err_map=errs[:, 3:6])

    def write_csv(self, path: Path) -> None:
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(CSV_COLUMNS)
            data = np.column_stack([self.t, self.ref, self.pose, self.cmd, self.err_robot, self.err_map])
            for row in data:
                writer.writerow(["" if not np.isfinite(v) else f"{v:.9g}" for v in row])
