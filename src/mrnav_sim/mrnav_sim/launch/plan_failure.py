"""Figure of a scene the planner could not solve (exit 3): where and between whom it failed.

The failure comes as the planner's failure report (:meth:`mrnav_planner.errors.PlanningError.report`, the
``plan_failure.json`` a run's planner node writes beside ``plan.json``): ``robot``, ``headline``, and where known
``blocker``, ``place`` [x, y] [m], ``also`` and ``paths`` (name -> [[x, y], ...] [m], map frame).

One panel: the map; every robot's start (o), goal (x) and solo path (its own shortest path, no other robots) in
grey; the robot that could not be placed and the robot it could not get past in colour, named (or the robots
that have no path of their own); a ring of radius 2 radii + clearance round the place named; the error's words
under the map. Drawn by the ``plan`` command's ``--plot`` / ``--fleet-plot`` and by ``bringup``
(``plan_failure.png``).

matplotlib is imported lazily with the Agg backend.
"""
from __future__ import annotations

import textwrap

import numpy as np

from mrnav_sim.launch.report_plots import draw_workspace
from mrnav_sim.model.scenario import Scenario

FIGURE_DPI = 110  # [dots per inch]
WORDS_WIDTH = 120  # [characters] per line of the error's words, under the map
LEGEND_WIDTH = 4.0  # [in] beside the map
FAILED, BLOCKER = "tab:red", "tab:blue"


def plot_plan_failure(scenario: Scenario, failure: dict, path) -> None:
    """Write the figure of ``failure`` (a failure report, see the module's docstring) planning ``scenario`` to
    ``path`` (PNG, PDF or SVG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    robot, blocker = failure["robot"], failure.get("blocker")
    also = tuple(failure.get("also") or ())
    paths = {k: np.asarray(v, dtype=float).reshape(-1, 2) for k, v in (failure.get("paths") or {}).items()}
    place = failure.get("place")
    x0, y0, x1, y1 = scenario.workspace.bounds
    map_w = 8.0  # [in]
    map_h = float(np.clip(map_w * (y1 - y0) / max(x1 - x0, 1e-9), 2.0, 8.0))
    words = textwrap.wrap(failure.get("headline", ""), WORDS_WIDTH)
    text_h = 0.15 * len(words) + 0.1  # [in]
    fig_w, fig_h = map_w + LEGEND_WIDTH, map_h + text_h + 1.0
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=FIGURE_DPI)
    ax = fig.add_axes((0.6 / fig_w, (text_h + 0.6) / fig_h, (map_w - 0.7) / fig_w, (map_h - 0.1) / fig_h))
    fig.text(0.6 / fig_w, 0.1 / fig_h, "\n".join(words), fontsize=8, va="bottom", ha="left", family="monospace")
    draw_workspace(ax, scenario)
    named = {name: FAILED for name in (robot, *also)}
    if blocker is not None:
        named[blocker] = BLOCKER
    for task in scenario.robots:  # the others first, in grey: the named ones drawn over them
        if task.name in named:
            continue
        if task.name in paths:  # dashed, over the named robots' paths it may run along
            ax.plot(paths[task.name][:, 0], paths[task.name][:, 1], color="0.45", lw=0.9, ls=(0, (3, 2)), zorder=4.8)
        ax.plot(*task.start, "o", mfc="none", mec="0.45", ms=7, zorder=3)
        ax.plot(*task.goal, "x", color="0.45", ms=6, zorder=3)
        _name(ax, task.name, task.start, "0.35", 8, (x0, x1), below=True)  # (the named robots' paths pass above)
    for task in scenario.robots:
        colour = named.get(task.name)
        if colour is None:
            continue
        if task.name == blocker:
            role = "the robot it could not get past"
        elif not paths:
            role = "has no path of its own" if task.name == robot else "has none either"
        else:
            role = "could not be placed"
        width = 5.0 if task.name == blocker else 2.0  # wider under the other: where their paths coincide, a rim
        if task.name in paths:
            xy = paths[task.name]
            ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=width, zorder=4 if task.name == blocker else 4.5,
                    label=f"{task.name}: {role} (solo path)", solid_capstyle="butt")
        else:
            ax.plot([], [], color=colour, lw=width, label=f"{task.name}: {role}")
        ax.plot(*task.start, "o", mfc="none", mec=colour, ms=10, mew=2, zorder=5)
        ax.plot(*task.goal, "x", color=colour, ms=9, mew=2.5, zorder=5)
        _name(ax, task.name, task.start, colour, 9, (x0, x1))
    if len(paths) > len(named):
        ax.plot([], [], color="0.45", lw=0.9, ls=(0, (3, 2)), label="the other robots' solo paths")
    if place is not None:
        need = 2 * scenario.robot.radius + scenario.clearance
        ax.add_patch(Circle(tuple(place), need, fill=False, ec="k", lw=1.8, ls="--", zorder=6))
        ax.plot(*place, "+", color="k", ms=8, mew=1.2, zorder=3.5,  # under the starts and goals it may lie on
                label=f"where it failed: ({place[0]:.2f}, {place[1]:.2f}) m, ring 2 radii + clearance")
    pad = 0.02 * max(x1 - x0, y1 - y0)  # the workspace only: grown outlines beyond its frame are cut
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if blocker is not None:  # (who could not get past whom, or away from its start before the other came: the words)
        said = f"{robot} and {blocker} cannot get past each other"
    elif not paths:
        said = "no path for " + ", ".join((robot, *also))
    else:
        said = f"{robot} could not be placed"
    ax.set_title(f"{scenario.name}: no plan (exit 3): {said}", fontsize=10, loc="left")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)


def _name(ax, name: str, at, colour, size: float, span: tuple, below: bool = False) -> None:
    """``name`` beside the start ``at`` (x, y) [m]: above it (``below``: under it) to the right, or to the left in
    the right tenth of the workspace's x ``span`` (x0, x1) [m] (it stays inside the map)."""
    left = at[0] > span[1] - 0.1 * (span[1] - span[0])
    ax.annotate(name, at, xytext=(-6 if left else 6, -6 if below else 6), textcoords="offset points", color=colour,
                fontsize=size, ha="right" if left else "left", va="top" if below else "bottom", zorder=6)
