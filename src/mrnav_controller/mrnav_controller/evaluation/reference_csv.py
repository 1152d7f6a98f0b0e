"""Reading and writing reference CSV files (header ``t,x,y`` or ``t,x,y,yaw``, uniform sample time, SI units).

The ``yaw`` column [rad] (optional) holds the reference's own headings, e.g. a plan's orientations: with it
the reference's turns in place (position kept, heading changed) are tracked as turns, as in the graph;
without it a reference at rest is a wait.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np


MAX_SAMPLE_TIME = 1.0
"""Longest sample time [s] a reference may have (a scenario's limit: beyond it, a unit slip)."""


class ReferenceError(ValueError):
    """A reference CSV that cannot be used; the message says why and where."""


def read_reference(path: str | Path) -> tuple[np.ndarray, float, np.ndarray | None]:
    """Read a reference file.

    Returns
    -------
    xy : (K, 2) array [m], K >= 2
    dt : float
        Sample time [s] (uniform spacing of ``t``).
    yaw : (K,) array [rad], or None for a ``t,x,y`` file

    Raises
    ------
    ReferenceError
        Missing or unreadable file, wrong header, non-numeric or non-finite
        values, fewer than 2 rows, or non-uniform / non-increasing ``t``.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ReferenceError(f"reference file {p} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReferenceError(f"cannot read reference file {p}: {exc}") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark (Excel's "CSV UTF-8") is not part of the header
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    if not rows:
        raise ReferenceError(f"reference file {p} is empty (expected a header 't,x,y' and rows)")
    header = [c.strip().lower() for c in rows[0]]
    if header not in (["t", "x", "y"], ["t", "x", "y", "yaw"]):
        raise ReferenceError(f"reference file {p}: header must be 't,x,y' or 't,x,y,yaw', got {','.join(rows[0])!r}")
    columns = ",".join(header)
    values = []
    for line_no, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ReferenceError(f"reference file {p}, line {line_no}: expected {len(header)} values {columns}, "
                                 f"got {len(row)}")
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise ReferenceError(f"reference file {p}, line {line_no}: not a number in {','.join(row)!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise ReferenceError(f"reference file {p}, line {line_no}: NaN or infinite value")
        values.append(vals)
    if len(values) < 2:
        raise ReferenceError(f"reference file {p}: needs at least 2 samples, got {len(values)}")
    arr = np.array(values)
    dts = np.diff(arr[:, 0])
    if np.any(dts <= 0):
        bad = int(np.argmax(dts <= 0)) + 3
        raise ReferenceError(f"reference file {p}, line {bad}: t must increase strictly")
    dt = float(np.mean(dts))
    if np.max(np.abs(dts - dt)) > 1e-6 + 1e-3 * dt:
        bad = int(np.argmax(np.abs(dts - dt))) + 3
        raise ReferenceError(f"reference file {p}, line {bad}: t is not uniformly sampled "
                             f"(steps from {dts.min():g} to {dts.max():g} s)")
    if dt > MAX_SAMPLE_TIME:
        raise ReferenceError(f"reference file {p}: t steps by {dt:g} s, more than {MAX_SAMPLE_TIME:g} s (t is in "
                             f"seconds: milliseconds given for seconds?)")
    # a heading wound up over turns may pass 2 pi (a plan's is continuous), but not by leaps of a quarter turn a
    # sample: a column in degrees does both
    if arr.shape[1] == 4 and np.max(np.abs(arr[:, 3])) > 2.0 * math.pi \
            and np.max(np.abs(np.diff(arr[:, 3]))) > 0.5 * math.pi:
        worst = int(np.argmax(np.abs(arr[:, 3]) > 2.0 * math.pi))  # the first such line
        raise ReferenceError(f"reference file {p}, line {worst + 2}: yaw {arr[worst, 3]:g} rad is beyond a full turn, "
                             f"with steps of more than a quarter turn a sample (yaw is in radians: degrees given for "
                             f"radians?)")
    return arr[:, 1:3], dt, (arr[:, 3] if arr.shape[1] == 4 else None)


def write_reference(path: str | Path, xy: np.ndarray, dt: float, yaw: np.ndarray | None = None) -> None:
    """Write ``xy`` (K, 2) [m] sampled every ``dt`` [s] as a ``t,x,y`` CSV (``t,x,y,yaw`` with ``yaw`` (K,) [rad])."""
    xy = np.asarray(xy, dtype=float)
    if yaw is None:
        lines = ["t,x,y"] + [f"{k * dt:.6f},{x:.9f},{y:.9f}" for k, (x, y) in enumerate(xy)]
    else:
        lines = ["t,x,y,yaw"] + [f"{k * dt:.6f},{x:.9f},{y:.9f},{a:.9f}"
                                 for k, ((x, y), a) in enumerate(zip(xy, np.asarray(yaw, dtype=float)))]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
