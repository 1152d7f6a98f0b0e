"""Figures of a run, matching the paper's: Fig. 7 (plan + PSO cost), Fig. 12 (paths), Figs. 13-15 (errors),
Fig. 16 (wheel speeds), and a safety figure (robot separations and obstacle gaps over time).
Matplotlib (Agg) only here; the cores never import it."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from mrnav_sim.model.geometry import Circle, Polygon
from mrnav_sim.launch.run_log import RobotLog
from mrnav_sim.model.scenario import Scenario


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_workspace(ax, scenario: Scenario) -> None:
    """Workspace frame, obstacles (filled) and their inflation by radius + clearance (dashed) on ``ax``; a scenario's
    map as an image (occupied dark, unknown light grey) with the blocks the planner keeps clear of outlined."""
    from matplotlib.patches import Circle as CirclePatch, Polygon as PolygonPatch

    xmin, ymin, xmax, ymax = scenario.workspace.bounds
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="k", lw=1)
    margin = scenario.safety_radius
    occ = scenario.occupancy
    if occ is not None:  # the map itself under it all: occupied dark, unknown light grey, free white
        shade = np.where(occ.values == 100, 0.3, np.where(occ.values == -1, 0.8, 1.0))
        x0, y0, x1, y1 = occ.bounds
        ax.imshow(shade, cmap="gray", vmin=0.0, vmax=1.0, origin="lower", extent=(x0, x1, y0, y1),
                  interpolation="nearest", zorder=0)
    for k, ob in enumerate(scenario.obstacles):
        if scenario.map_from is not None and k >= scenario.map_from:  # the map's blocks: outlined over the map
            ax.add_patch(PolygonPatch(ob.array, closed=True, fill=False, lw=0.5, edgecolor="0.45"))
            continue
        if isinstance(ob, Circle):
            ax.add_patch(CirclePatch(ob.center, ob.radius, color="0.55"))
            ax.add_patch(CirclePatch(ob.center, ob.radius + margin, fill=False, ls="--", lw=0.6, color="0.4"))
        elif isinstance(ob, Polygon):
            ax.add_patch(PolygonPatch(ob.array, closed=True, color="0.55"))
            _grown_outline(ax, ob, margin)
    ax.set_aspect("equal")
    ax.set_xlim(xmin - 0.1, xmax + 0.1)
    ax.set_ylim(ymin - 0.1, ymax + 0.1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


GROWN_SAMPLES = 240
"""Grid points along the longer side of a polygon's box for its grown outline (:func:`_grown_outline`)."""


def grown_outline(polygon: Polygon, margin: float) -> tuple:
    """(x (N,), y (M,), signed distance (M, N) [m]) on a grid round ``polygon`` ``margin`` [m] and a little more
    beyond it: the contour at ``margin`` is the polygon grown by ``margin`` (every point that far from it, rounded
    at its corners), as the dashed circles round the pillars."""
    x0, y0, x1, y1 = polygon.bounds()
    pad = margin + 0.05
    step = max(x1 - x0 + 2 * pad, y1 - y0 + 2 * pad) / GROWN_SAMPLES
    x = np.arange(x0 - pad, x1 + pad + step, step)
    y = np.arange(y0 - pad, y1 + pad + step, step)
    gx, gy = np.meshgrid(x, y)
    d = polygon.signed_distance(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
    return x, y, d


def _grown_outline(ax, polygon: Polygon, margin: float) -> None:
    """The polygon grown by ``margin`` [m] dashed on ``ax`` (where a robot's centre may not come)."""
    if margin <= 0.0:
        return
    x, y, d = grown_outline(polygon, margin)
    ax.contour(x, y, d, levels=[margin], colors="0.4", linewidths=0.6, linestyles="--")


def robot_colors(n: int) -> list:
    """One colour per robot for ``n`` robots: tab10 up to 10, tab20's pairs up to 20, then tab20b's and tab20c's
    (60 colours, none repeated up to 60 robots; beyond, they repeat)."""
    plt = _plt()
    if n <= 10:
        cmap = plt.get_cmap("tab10")
        return [cmap(i) for i in range(n)]
    palette = [plt.get_cmap(name)(k) for name in ("tab20", "tab20b", "tab20c") for k in range(20)]
    return [palette[i % len(palette)] for i in range(n)]


OVERLAY_FROM = 7
"""From this many robots on, the time-series figures overlay the robots in one panel per quantity instead of one
row per robot (25 rows would be unreadable)."""


LEGEND_UP_TO = 40
"""Robots named in a figure's legend up to this many; beyond, the legend would be wider than the figure (100 robots:
four columns cut off at its edge) and its 60 colours repeat anyway, so there is none."""


def _legend_outside(ax, fontsize: int = 8, max_rows: int = 26) -> None:
    """The legend to the right of the axes, never on the data; in columns of at most ``max_rows`` entries (none
    beyond :data:`LEGEND_UP_TO` robots and a few reference lines)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles and len(handles) <= LEGEND_UP_TO + 4:
        ax.legend(handles, labels, fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  ncol=-(-len(handles) // max_rows), borderaxespad=0.0)


def _robot_handles(names, colors):
    """One legend entry per robot (its colour), plus nothing else: line styles are explained in the title."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color=c, lw=2, label=n) for n, c in zip(names, colors)]


def _plan_figure(plt, scenario: Scenario, plans: dict, colors, out: Path) -> Path:
    """Fig. 7 of ``plans`` (robot name -> plan report entry) to ``out/fig07_plan.png``; returns its path."""
    fig, (ax, axc) = plt.subplots(1, 2, figsize=(15, 6.5), gridspec_kw={"width_ratios": [1.2, 1]})
    draw_workspace(ax, scenario)
    for c, task in zip(colors, scenario.robots):
        entry = plans.get(task.name, {})
        qo = np.asarray(entry.get("qo_waypoints") or [], dtype=float)
        if qo.size:
            ax.plot(qo[:, 0], qo[:, 1], ":", color=c, lw=1)
        ref = entry.get("reference") or {}
        if ref.get("x"):
            ax.plot(ref["x"], ref["y"], "-", color=c, lw=2)
        ax.plot(*task.goal, "*", color=c, ms=12)
        ax.plot(*task.start, "o", mfc="none", mec=c, ms=10, mew=1.5, zorder=3)  # hollow: a goal on it shows
        hist = np.asarray(entry.get("cost_history") or [], dtype=float)
        if hist.size and hist[0] > 0:
            # Entry 0 is the initial swarm, entry i the best after iteration i: the x axis ends at the iteration
            # count the planner logs. Relative to each robot's start, so that short and long paths share a scale.
            axc.plot(np.arange(len(hist)), 100.0 * (hist / hist[0] - 1.0), color=c, label=task.name)
    ax.set_title("(a) QOPSO paths (solid) and quarter-orbit paths (dotted); o start, * goal", fontsize=10)
    if len(scenario.robot_names) <= LEGEND_UP_TO:
        ax.legend(handles=_robot_handles(scenario.robot_names, colors), fontsize=7, loc="upper left",
                  bbox_to_anchor=(1.01, 1.0), ncol=1 + len(colors) // 26, borderaxespad=0.0)
    axc.set_title("(b) best PSO cost per iteration, relative to the initial swarm's", fontsize=10)
    axc.set_xlabel("iteration (0: initial swarm)")
    axc.set_ylabel("cost change [%]")
    axc.grid(alpha=0.3)
    if not axc.lines:
        axc.text(0.5, 0.5, "no PSO run: every first path was already straight", ha="center", va="center",
                 transform=axc.transAxes, fontsize=10, color="0.3")
    fig.tight_layout()
    path = out / "fig07_plan.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(scenario: Scenario, logs: list[RobotLog], plan_report: dict, out: Path,
                  scored: Optional[Scenario] = None) -> list[Path]:
    """Write the run's figures into ``out``; returns their paths. Fig. 7 shows the plans of ``plan_report`` with
    ``scenario``'s starts and goals; the driven paths (Fig. 12) are marked with the goals of ``scored``, the
    scenario the run's metrics were measured against (a task list's last goals, the goals served; default
    ``scenario``)."""
    plt = _plt()
    out = Path(out)
    colors = robot_colors(len(logs))
    plans = {r.get("name"): r for r in plan_report.get("robots", [])}
    paths = []

    # Fig. 7: planned paths (quarter-orbit path and final path) and PSO cost history; only where the plan report
    # is (a launcher of a split graph without the planner has none: it drew the map alone and "no PSO run")
    if plans:
        paths.append(_plan_figure(plt, scenario, plans, colors, out))

    # Fig. 12: desired versus actual paths.
    fig, ax = plt.subplots(figsize=(9.5, 7.5))
    draw_workspace(ax, scenario)
    for c, log in zip(colors, logs):
        # the reference each step was tracked against: every plan in force over the run (a task list's, the goals
        # served, re-plans), not only the scenario plan of plan.json
        if np.any(np.isfinite(log.ref[:, 0])):
            ax.plot(log.ref[:, 0], log.ref[:, 1], "--", color=c, lw=1.5)
        else:
            ref = plans.get(log.name, {}).get("reference") or {}
            if ref.get("x"):
                ax.plot(ref["x"], ref["y"], "--", color=c, lw=1.5)
        ax.plot(log.pose[:, 0], log.pose[:, 1], "-", color=c, lw=1, alpha=0.9)
        task = (scored or scenario).task(log.name)
        ax.plot(*task.goal, "*", color=c, ms=12)
        # hollow, over the stars: a start that is another robot's goal (a swap, a rotation) shows round it
        ax.plot(*task.start, "o", mfc="none", mec=c, ms=10, mew=1.5, zorder=3)
    worst = max((float(np.nanmax(np.hypot(log.err_map[:, 0], log.err_map[:, 1]))) for log in logs
                 if np.any(np.isfinite(log.err_map[:, 0]))), default=float("nan"))
    grown = "; dashed: obstacles grown by radius + clearance" if scenario.obstacles[:scenario.map_from] else ""
    ax.set_title(f"Desired (dashed) and actual paths; largest position error {100 * worst:.2f} cm\n"
                 f"o start, * goal{grown}", fontsize=10)
    if len(logs) <= LEGEND_UP_TO:
        ax.legend(handles=_robot_handles([log.name for log in logs], colors), fontsize=8, loc="upper left",
                  bbox_to_anchor=(1.01, 1.0), ncol=1 + len(logs) // 26, borderaxespad=0.0)
    fig.tight_layout()
    paths.append(out / "fig12_paths.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    # Figs. 13-15: tracking errors over time, one row per robot (all robots in one row when there are many).
    overlay = len(logs) >= OVERLAY_FROM
    rows = 1 if overlay else len(logs)
    fig, axes = plt.subplots(rows, 3, figsize=(15 if overlay else 13, 4.0 if overlay else 2.8 * rows), squeeze=False,
                             sharex=True)
    for i, (c, log) in enumerate(zip(colors, logs)):
        row = 0 if overlay else i
        for col, (label, unit, scale) in enumerate((("x error", "cm", 100), ("y error", "cm", 100),
                                                     ("yaw error", "rad", 1))):
            a = axes[row, col]
            a.plot(log.t, scale * log.err_map[:, col], color=c, lw=1, label=log.name)
            a.set_ylabel(f"{label} [{unit}]")
            a.grid(alpha=0.3)
            if row == 0:
                a.set_title(f"{label}, reference minus robot (map)", fontsize=10)
        if not overlay:
            axes[row, 0].annotate(log.name, xy=(0.02, 0.85), xycoords="axes fraction", fontsize=9, weight="bold")
    if overlay:
        _legend_outside(axes[0, 2], fontsize=7, max_rows=13)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    fig.tight_layout()
    paths.append(out / "fig13_15_errors.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)

    # Fig. 16: wheel speeds. The +-limit lines only where the speeds come near them: otherwise they would take
    # the scale and flatten the curves (the limit is in the title).
    limit = scenario.robot.max_wheel_speed
    if overlay:
        fig, axes = plt.subplots(2, 1, figsize=(12, 6.5), squeeze=False, sharex=True)
        for c, log in zip(colors, logs):
            axes[0, 0].plot(log.t, log.cmd[:, 0], color=c, lw=1, label=log.name)
            axes[1, 0].plot(log.t, log.cmd[:, 1], color=c, lw=1)
        axes[0, 0].set_ylabel("left wheel [m/s]")
        axes[1, 0].set_ylabel("right wheel [m/s]")
        _legend_outside(axes[0, 0], fontsize=7, max_rows=13)
    else:
        fig, axes = plt.subplots(len(logs), 1, figsize=(10, 2.4 * len(logs)), squeeze=False, sharex=True)
        for (a,), c, log in zip(axes, colors, logs):
            a.plot(log.t, log.cmd[:, 0], color=c, lw=1, label="left")
            a.plot(log.t, log.cmd[:, 1], color=c, lw=1, ls="--", label="right")
            a.set_ylabel(f"{log.name}\nwheel speed [m/s]")
            _legend_outside(a, fontsize=7)
    for (a,) in axes:
        peak = max((float(np.nanmax(np.abs(line.get_ydata()))) for line in a.lines
                    if np.any(np.isfinite(line.get_ydata()))), default=0.0)
        if peak > 0.8 * limit:
            a.axhline(limit, color="r", lw=0.6, ls=":")
            a.axhline(-limit, color="r", lw=0.6, ls=":")
        a.grid(alpha=0.3)
    axes[0, 0].set_title(f"wheel rim speeds commanded (limit +-{limit:g} m/s)", fontsize=10)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    paths.append(out / "fig16_wheel_speeds.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)

    paths.append(out / "safety.png")
    _safety_figure(plt, scenario, logs, colors, paths[-1])
    return paths


def _safety_figure(plt, scenario: Scenario, logs: list[RobotLog], colors, path: Path) -> None:
    """Distance to the nearest other robot and footprint gap to the nearest obstacle or wall, over time."""
    from mrnav_sim.model.geometry import min_signed_distance, wall_distance

    r = scenario.robot.radius
    dt = scenario.sample_time
    fig, (ax_r, ax_o) = plt.subplots(1, 2, figsize=(15, 4.6))
    by_step = [{round(t / dt): p for t, p in zip(log.t, log.pose[:, :2])} for log in logs]
    for i, (c, log) in enumerate(zip(colors, logs)):
        if len(logs) > 1:
            steps = sorted(by_step[i])
            nearest = [min((float(np.hypot(*(by_step[i][k] - by_step[j][k]))) for j in range(len(logs))
                            if j != i and k in by_step[j]), default=np.nan) for k in steps]
            ax_r.plot(np.asarray(steps) * dt, nearest, color=c, lw=1, label=log.name)
        xy = log.pose[:, :2]
        ok = np.all(np.isfinite(xy), axis=1)
        gap = wall_distance(scenario.workspace.bounds, xy[ok]) - r
        if scenario.obstacles:
            gap = np.minimum(gap, min_signed_distance(list(scenario.obstacles), xy[ok]) - r)
        ax_o.plot(log.t[ok], gap, color=c, lw=1, label=log.name)
    ax_r.axhline(2 * r, color="r", lw=0.8, ls="--", label="contact (2 radii)")
    ax_r.axhline(2 * r + scenario.clearance, color="k", lw=0.8, ls=":", label="planned minimum")
    ax_r.set_title("distance to the nearest other robot (centres)")
    ax_r.set_ylabel("[m]")
    ax_o.axhline(0.0, color="r", lw=0.8, ls="--", label="contact")
    ax_o.axhline(scenario.clearance, color="k", lw=0.8, ls=":", label="clearance")
    ax_o.set_title("gap between footprint and nearest obstacle or wall")
    ax_o.set_ylabel("[m]")
    for a in (ax_r, ax_o):
        a.set_xlabel("t [s]")
        a.set_ylim(bottom=min(0.0, a.get_ylim()[0]))  # whole curves: no cut at the top
        a.grid(alpha=0.3)
    _legend_outside(ax_o, fontsize=7, max_rows=15)  # the robots' colours and both panels' reference lines
    ax_r.legend(handles=[h for h, lab in zip(*ax_r.get_legend_handles_labels()) if lab in
                         ("contact (2 radii)", "planned minimum")], fontsize=7, loc="upper center",
                bbox_to_anchor=(0.5, -0.14), ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
