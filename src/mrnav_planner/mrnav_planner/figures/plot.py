"""Figure of a plan: (a) workspace, obstacles, QO and final paths (paper Fig. 7a); (b) PSO cost history (Fig. 7b).

matplotlib is imported lazily with the Agg backend; nothing else in the planner imports it.
"""
from __future__ import annotations

import numpy as np

from mrnav_sim.launch.report_plots import draw_workspace
from mrnav_sim.model.scenario import Scenario

from mrnav_planner.planner import Plan


def plot_plan(scenario: Scenario, plan: Plan, path: str) -> None:
    """Write the two-panel figure to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(16, 6))
    draw_workspace(ax, scenario)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (r, task) in enumerate(zip(plan.robots, scenario.robots)):
        c = colors[i % len(colors)]
        ax.plot(r.qo_waypoints[:, 0], r.qo_waypoints[:, 1], ":", color=c, lw=1, label=f"{r.name} QO path")
        ax.plot(r.reference.x, r.reference.y, "-", color=c, lw=2,
                label=f"{r.name} QOPSO {r.length_m:.2f} m" + (f", delay {r.start_delay_s:.1f} s" if r.start_delay_s else ""))
        ax.plot(*task.start, "o", color=c)
        ax.plot(*task.goal, "*", color=c, ms=12)
        hist = np.asarray(r.cost_history, dtype=float)
        if hist.size and hist[0] > 0:  # relative to each robot's initial swarm: short and long paths share a scale
            bx.plot(range(len(hist)), 100.0 * (hist / hist[0] - 1.0), "-o", ms=3, color=c,
                    label=f"{r.name} ({r.iterations} iterations)")
    ax.set_title(f"(a) {scenario.name}: quarter-orbit and QOPSO paths")
    n_rows = 26  # legends beside the axes, never on the paths, goals or obstacles
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              ncol=-(-len(ax.get_legend_handles_labels()[0]) // n_rows))
    bx.set_xlabel("PSO iteration (0: initial swarm)")
    bx.set_ylabel("best cost (length + penalty) change [%]")
    bx.set_title("(b) PSO best cost per iteration, relative to the initial swarm's")
    bx.grid(True, alpha=0.3)
    if bx.lines:
        bx.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  ncol=-(-len(bx.lines) // n_rows))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
