"""Motions joined from several plans (two phases, moves one robot at a time): where a motion first moves, its
rest along the way, and the timing notes said of it anew (the plans' own timing notes dropped).

Plain numpy; positions in metres, headings in radians, times in samples of T unless said.
"""
from __future__ import annotations

import numpy as np


TIMING_NOTES = ("waits or slows down along its path (", "slows down along its path (", "start delayed by ")
"""The starts of a phase's timing notes (its waits, slowing down, start delay): a plan of two phases says its own."""


def rest_samples(xy: np.ndarray, yaw: np.ndarray) -> int:
    """Samples at rest (neither moving nor turning) of the motion ``xy`` (K, 2) [m], ``yaw`` (K,) [rad] between its
    first and its last move."""
    same = np.all(xy[1:] == xy[:-1], axis=1) & (yaw[1:] == yaw[:-1])
    moving = np.flatnonzero(~same)
    return int(np.count_nonzero(same[moving[0]:moving[-1]])) if len(moving) else 0


def joined_timing_notes(xy: np.ndarray, yaw: np.ndarray, k0: int, dt: float) -> list:
    """The timing notes of a robot's motion joined from several plans (``xy`` (K, 2) [m], ``yaw`` (K,) [rad] from
    its first move on, ``k0`` samples of T = ``dt`` [s] at its start before): its rest along the way, its start
    delay."""
    out = []
    rest = rest_samples(xy, yaw)
    if rest:
        out.append(f"waits along its way ({rest * dt:.1f} s at rest in all, turns in place not counted) to let others "
                   f"pass")
    if k0:
        out.append(f"start delayed by {k0 * dt:.1f} s to keep clear of other robots")
    return out


def first_move(xy: np.ndarray, yaw: np.ndarray) -> int:
    """Index of the last sample before the motion (xy (K, 2) [m], yaw (K,) [rad]) first moves or turns (0 if never)."""
    moving = np.flatnonzero(np.any(xy != xy[0], axis=1) | (yaw != yaw[0]))  # a turn in place moves too
    return max(int(moving[0]) - 1, 0) if len(moving) else 0
