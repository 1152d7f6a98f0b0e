"""Figure of a coordinated fleet plan: who drives where, who waits where and for how long, and how close.

Three panels: (a) the paths over the obstacles, with a marker where a robot stands still before its
goal (size grows with the wait, label = seconds); (b) the space-time view, distance travelled
along its own path over time per robot (flat stretches are waits); (c) every robot's distance to
its nearest neighbour over time, against the required 2 radii + clearance.

matplotlib is imported lazily with the Agg backend; no core module imports this one.
"""
from __future__ import annotations

import numpy as np

from mrnav_sim.launch.report_plots import draw_workspace
from mrnav_sim.model.scenario import Scenario

from mrnav_planner.planner import Plan


def _from_t0(plan: Plan, dt: float) -> list:
    out = []
    for r in plan.robots:
        k0 = int(round(r.reference.t[0] / dt))
        out.append(np.vstack([np.repeat(r.reference.xy[:1], k0, axis=0), r.reference.xy]))
    return out


def waits(xy: np.ndarray, dt: float, min_wait: float = 0.5) -> list:
    """(x, y, seconds) of every stop of at least ``min_wait`` [s] before the last motion (start included)."""
    moving = np.hypot(*np.diff(xy, axis=0).T) > 1e-9
    if not moving.any():
        return []
    last = int(np.flatnonzero(moving)[-1])
    out, k = [], 0
    while k <= last:
        if not moving[k]:
            j = k
            while j <= last and not moving[j]:
                j += 1
            if (j - k) * dt >= min_wait:
                out.append((float(xy[k, 0]), float(xy[k, 1]), (j - k) * dt))
            k = j
        else:
            k += 1
    return out


LABELLED_WAITS = 10
"""Waits that get a text label in panel (a), the longest first (the others are marked by their square only)."""


def plot_fleet(scenario: Scenario, plan: Plan, path: str) -> None:
    """Write the three-panel figure to ``path`` (PNG, PDF or SVG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dt = scenario.sample_time
    motions = _from_t0(plan, dt)
    fig = plt.figure(figsize=(14, 6.2))
    ax = fig.add_subplot(1, 2, 1)
    bx = fig.add_subplot(2, 2, 2)
    cx = fig.add_subplot(2, 2, 4, sharex=bx)
    draw_workspace(ax, scenario)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    h = max(len(m) for m in motions)
    t = np.arange(h) * dt
    pos = np.stack([m[np.minimum(np.arange(h), len(m) - 1)] for m in motions], axis=1)  # (h, n, 2)
    every = sorted(((secs, i, x, y) for i, m in enumerate(motions) for x, y, secs in waits(m, dt)), reverse=True)
    labelled = {(i, x, y) for secs, i, x, y in every[:LABELLED_WAITS]}  # the longest waits get a label
    placed_labels: list = []
    for i, (r, m) in enumerate(zip(plan.robots, motions)):
        c = colors[i % len(colors)]
        ax.plot(m[:, 0], m[:, 1], color=c, lw=1.6, label=r.name)
        ax.plot(*m[0], "o", color=c, ms=5)
        ax.plot(*m[-1], "x", color=c, ms=7, mew=2)
        for x, y, secs in waits(m, dt):
            ax.plot(x, y, "s", color=c, ms=6 + min(secs, 30) / 2, alpha=0.5)
            if (i, x, y) in labelled:
                # labels near one another are stacked upwards instead of printed over each other
                up = sum(1 for px, py in placed_labels if abs(px - x) < 0.8 and abs(py - y) < 0.25)
                placed_labels.append((x, y))
                ax.annotate(f"{r.name} waits {secs:.1f} s", (x, y), fontsize=7, xytext=(4, 4 + 9 * up),
                            textcoords="offset points")
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos[:, i], axis=0).T))])
        bx.plot(t, s, color=c, lw=1.3)
        others = np.delete(pos, i, axis=1)
        if others.shape[1]:
            near = np.min(np.hypot(*(others - pos[:, i:i + 1]).transpose(2, 0, 1)), axis=1)
            cx.plot(t, near, color=c, lw=1.0)
    need = 2 * scenario.robot.radius + scenario.clearance
    cx.axhline(need, color="k", ls="--", lw=1, label=f"2 radii + clearance = {need:.2f} m")
    cx.axhline(2 * scenario.robot.radius, color="r", ls=":", lw=1, label="contact (2 radii)")
    more = f", the {LABELLED_WAITS} longest labelled" if len(every) > LABELLED_WAITS else ""
    ax.set_title(f"(a) {scenario.name}: paths (o start, x goal, squares: waits{more})", fontsize=10)
    if len(plan.robots) <= 10:
        ax.legend(fontsize=7, loc="best")
    bx.set_ylabel("distance along own path [m]")
    bx.set_title("(b) space-time view: flat = waiting", fontsize=10)
    top = max(3 * need, 1.0)
    cx.set_xlabel("time [s]")
    cx.set_ylabel("nearest other robot [m]")
    cx.set_title(f"(c) distance to the nearest other robot (axis cut at {top:.2f} m: only the near passes show)",
                 fontsize=10)
    cx.set_ylim(0, top)
    cx.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
