"""Per-robot time series of a run, joined on the simulation step, and their CSV form (pure, no ROS)."""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrnav_sim.model.kinematics import wrap_angle

CSV_COLUMNS = ["t", "x_ref", "y_ref", "yaw_ref", "x", "y", "yaw", "v_left_cmd", "v_right_cmd",
               "ex", "ey", "eyaw", "ex_map", "ey_map", "eyaw_map", "x_odom", "y_odom", "yaw_odom"]
"""Columns of ``<robot>.csv``: time [s], reference pose of the timed plan [m, m, rad], actual (true) pose [m, m, rad],
wheel commands [m/s], errors per Eq. 6 in the robot frame [m, m, rad] and in the map frame [m, m, rad] (reference
minus true pose), and the pose the odometry reported [m, m, rad] (the true pose unless the scenario's disturbances
make it drift). Empty where absent."""


def reference_at(ref_t: np.ndarray, ref_pose: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Pose of a timed reference at times ``t``: held at its first pose before it starts, at its last after.

    Parameters
    ----------
    ref_t : (M,) increasing times [s]; ref_pose : (M, 3) poses [m, m, rad]; t : (K,) query times [s].
    Between samples the nearest earlier sample is taken (references are sampled at the simulation's T).
    """
    idx = np.searchsorted(ref_t, np.asarray(t, dtype=float) + 1e-9, side="right") - 1
    return ref_pose[np.clip(idx, 0, len(ref_t) - 1)]


def stitch_reference(old, new):
    """The reference in force over a run after a new plan: ``old`` (t (M,) [s], poses (M, 3)) before the new plan's
    first stamp, then ``new`` (t (N,), poses (N, 3)); ``new`` itself without ``old`` (None). A re-plan carries only
    the recent past of the robot's reference; the run's records need all of it."""
    if old is None or not len(old[0]):
        return new
    keep = np.asarray(old[0]) < float(new[0][0]) - 1e-9
    if not keep.any():
        return new
    return (np.concatenate([np.asarray(old[0])[keep], new[0]]), np.vstack([np.asarray(old[1])[keep], new[1]]))


def tracking_errors(pose: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Errors of Eq. 6 for poses (K, 3) against references (K, 3): (robot-frame (K, 3), map-frame (K, 3)).

    Map frame: reference minus robot, yaw wrapped to [-pi, pi). Robot frame: the map-frame position error
    rotated by the robot's yaw (ex along its heading, ey to its left), yaw error unchanged.
    """
    e_map = ref - pose
    e_map[:, 2] = wrap_angle(e_map[:, 2])
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    e_rob = np.column_stack([c * e_map[:, 0] + s * e_map[:, 1], -s * e_map[:, 0] + c * e_map[:, 1], e_map[:, 2]])
    return e_rob, e_map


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
    odom : (K, 3) pose the odometry reported [m, m, rad] (``pose`` when not recorded)
    """

    name: str
    t: np.ndarray
    pose: np.ndarray
    cmd: np.ndarray
    ref: np.ndarray
    err_robot: np.ndarray
    err_map: np.ndarray
    odom: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.odom is None:
            self.odom = self.pose

    @classmethod
    def from_steps(cls, name: str, dt: float, poses: dict[int, tuple], cmds: dict[int, tuple],
                   reference: tuple[np.ndarray, np.ndarray] | None,
                   odom: dict[int, tuple] | None = None) -> "RobotLog":
        """Build the log from per-step poses and commands ``{step: values}`` and the timed reference.

        ``reference`` is ``(ref_t (M,), ref_pose (M, 3))`` of the robot's plan, or None (no plan: the
        reference and error columns stay NaN). ``odom`` holds the odometry's poses per step (None: the
        true poses).
        """
        steps = sorted(poses)
        t = np.asarray(steps, dtype=float) * dt
        pose = np.array([poses[s] for s in steps], dtype=float).reshape(len(steps), 3)
        cmd = np.array([cmds.get(s, (np.nan, np.nan)) for s in steps], dtype=float).reshape(len(steps), 2)
        est = None if odom is None else np.array([odom.get(s, poses[s]) for s in steps],
                                                 dtype=float).reshape(len(steps), 3)
        if reference is None or len(steps) == 0:
            nan = np.full((len(steps), 3), np.nan)
            return cls(name=name, t=t, pose=pose, cmd=cmd, ref=nan, err_robot=nan.copy(), err_map=nan.copy(),
                       odom=est)
        ref = reference_at(reference[0], reference[1], t)
        e_rob, e_map = tracking_errors(pose, ref)
        return cls(name=name, t=t, pose=pose, cmd=cmd, ref=ref, err_robot=e_rob, err_map=e_map, odom=est)

    def until(self, t_end: float) -> "RobotLog":
        """The samples with ``t <= t_end`` [s]."""
        keep = self.t <= t_end + 1e-9
        return RobotLog(name=self.name, t=self.t[keep], pose=self.pose[keep], cmd=self.cmd[keep], ref=self.ref[keep],
                        err_robot=self.err_robot[keep], err_map=self.err_map[keep], odom=self.odom[keep])

    def write_csv(self, path: Path) -> None:
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(CSV_COLUMNS)
            data = np.column_stack([self.t, self.ref, self.pose, self.cmd, self.err_robot, self.err_map, self.odom])
            for row in data:
                writer.writerow(["" if not np.isfinite(v) else f"{v:.9g}" for v in row])
