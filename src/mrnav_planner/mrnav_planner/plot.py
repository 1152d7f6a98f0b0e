"""Figure of a plan: (a) workspace, obstacles, QO and final paths (paper Fig. 7a); (b) PSO cost history (Fig. 7b).

matplotlib is imported lazily with the Agg backend; nothing else in the planner imports it.
"""
from __future__ import annotations

from mrnav_sim.report_plots import draw_workspace
from mrnav_sim.scenario import Scenario

from .planner import Plan


def plot_plan(scenario: Scenario, plan: Plan, path: str) -> None:
    """Write the two-panel figure to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5.5))
    draw_workspace(ax, scenario)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (r, task) in enumerate(zip(plan.robots, scenario.robots)):
        c = colors[i % len(colors)]
        ax.plot(r.qo_waypoints[:, 0], r.qo_waypoints[:, 1], ":", color=c, lw=1, label=f"{r.name} QO path")
        ax.plot(r.reference.x, r.reference.y, "-", color=c, lw=2,
                label=f"{r.name} QOPSO {r.length_m:.2f} m" + (f", delay {r.start_delay_s:.1f} s" if r.start_delay_s else ""))
        ax.plot(*task.start, "o", color=c)
        ax.plot(*task.goal, "*", color=c, ms=12)
        bx.plot(range(len(r.cost_history)), r.cost_history, "-o", ms=3, color=c,
                label=f"{r.name} ({r.iterations} iterations)")
    ax.set_title(f"(a) {scenario.name}: quarter-orbit and QOPSO paths")
    ax.legend(fontsize=7, loc="best")
    bx.set_xlabel("PSO iteration")
    bx.set_ylabel("best cost (length + penalty) [m]")
    bx.set_title("(b) PSO best cost per iteration")
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
