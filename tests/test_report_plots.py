"""The run figures stay readable: legends off the data, PSO costs on a shared relative scale, no cut curves.

The figures are drawn from synthetic logs of 3 and 12 robots (no ROS); the test keeps the
figure objects (``plt.close`` is intercepted) and inspects their axes.
"""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_sim.launch.report_plots import write_figures
from mrnav_sim.launch.run_log import RobotLog
from mrnav_sim.model.scenario import parse_scenario

T = 0.1


def _scenario(n: int):
    # Lanes 4 m from the lower wall and farther from the upper one: mid-way the footprint gap exceeds 3 m.
    robots = [{"name": f"r{i:02d}", "start": [1.0, 4.0 + 0.8 * i], "goal": [9.0, 4.0 + 0.8 * i]} for i in range(n)]
    return parse_scenario({"name": f"plots-{n}", "workspace": {"xmin": 0, "ymin": 0, "xmax": 10, "ymax": 8 + 0.8 * n},
                           "obstacles": [{"type": "circle", "center": [5.0, 0.6], "radius": 0.2}], "robots": robots})


def _inputs(n: int):
    scenario = _scenario(n)
    logs, plans = [], []
    k = np.arange(200)
    for i, task in enumerate(scenario.robots):
        x = 1.0 + 8.0 * k / k[-1]
        y = np.full_like(x, task.start[1])
        poses = {int(s): (x[s], y[s], 0.0) for s in k}
        cmds = {int(s): (0.2, 0.2) for s in k}
        ref = (k * T, np.column_stack([x, y, np.zeros_like(x)]))
        logs.append(RobotLog.from_steps(task.name, T, poses, cmds, ref))
        # Costs of very different sizes: on one absolute scale every curve but the longest would look flat.
        base = 8.0 * (i + 1)
        plans.append({"name": task.name, "iterations": 6, "cost_history": [base * (1 - 0.01 * min(j, 4))
                                                                          for j in range(7)],
                      "reference": {"x": list(x), "y": list(y)}, "qo_waypoints": [[1.0, y[0]], [9.0, y[0]]]})
    return scenario, logs, {"robots": plans}


@pytest.fixture
def figures(monkeypatch, tmp_path):
    import matplotlib.pyplot as plt

    kept = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))

    def draw(n):
        kept.clear()
        scenario, logs, plan = _inputs(n)
        paths = write_figures(scenario, logs, plan, tmp_path / f"n{n}")
        return dict(zip((p.name for p in paths), kept))

    (tmp_path / "n3").mkdir()
    (tmp_path / "n12").mkdir()
    yield draw
    close("all")


def _overlaps(fig, ax) -> bool:
    fig.canvas.draw()
    legend = ax.get_legend()
    if legend is None:
        return False
    a, b = legend.get_window_extent(), ax.get_window_extent()
    return a.overlaps(b)


@pytest.mark.parametrize("n", [3, 12])
def test_legends_sit_beside_the_data(figures, n):
    figs = figures(n)
    for name, fig in figs.items():
        for ax in fig.axes:
            if ax.get_legend() is not None and len(ax.get_legend().get_texts()) > 2:
                assert not _overlaps(fig, ax), f"{name}: legend on the data"


def test_pso_costs_share_a_relative_scale_and_end_at_the_logged_iterations(figures):
    fig = figures(3)["fig07_plan.png"]
    cost_ax = fig.axes[1]
    for line in cost_ax.lines:
        x, y = line.get_xdata(), line.get_ydata()
        assert x[0] == 0 and x[-1] == 6  # iteration 0 is the initial swarm; 6 iterations as the planner logs
        assert y[0] == 0.0 and y[-1] == pytest.approx(-4.0)  # every robot's 4 % improvement reads the same


def test_wheel_speeds_use_their_scale_and_safety_curves_are_whole(figures):
    figs = figures(3)
    for ax in figs["fig16_wheel_speeds.png"].axes:
        assert ax.get_ylim()[1] < 0.5  # 0.2 m/s commands: the 1 m/s limit lines are left out
    safety = figs["safety.png"]
    gap_ax = safety.axes[1]
    highest = max(float(np.nanmax(line.get_ydata())) for line in gap_ax.lines)
    assert highest > 3.0 and gap_ax.get_ylim()[1] >= highest  # no cut at 3 m


def test_many_robots_share_one_row_per_quantity(figures):
    figs = figures(12)
    assert len(figs["fig13_15_errors.png"].axes) == 3
    assert len(figs["fig16_wheel_speeds.png"].axes) == 2


def test_a_map_scenario_draws_the_map_under_its_blocks():
    """The scenario's map as an image (occupied dark, unknown light grey, free white) and the blocks the planner keeps
    clear of outlined, not filled; the file's own obstacles filled as before."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml

    from conftest import REPO
    from mrnav_sim.launch.report_plots import draw_workspace

    doc = yaml.safe_load((REPO / "config" / "lab_map.yaml").read_text())
    doc["map"] = str(REPO / "config" / "maps" / "lab.yaml")
    doc["obstacles"] = [{"type": "circle", "center": [4.5, 3.0], "radius": 0.2}]
    scn = parse_scenario(doc, str(REPO / "config" / "lab_map.yaml"))
    fig, ax = plt.subplots()
    try:
        draw_workspace(ax, scn)
        assert len(ax.images) == 1
        shade = np.asarray(ax.images[0].get_array())
        assert shade.shape == (80, 120) and set(np.unique(shade)) == {0.3, 0.8, 1.0}
        outlined = [p for p in ax.patches if not p.get_fill()]
        assert len(outlined) == len(scn.obstacles) - scn.map_from + 1  # the map's blocks and the circle's margin
        assert sum(1 for p in ax.patches if p.get_fill()) == 1  # the file's own circle
    finally:
        plt.close(fig)


def test_desired_paths_are_the_references_tracked_not_only_the_scenario_plan(monkeypatch, tmp_path):
    """Fig. 12's dashed lines are the reference of every step (a task's or a served goal's legs too): drawn from
    plan.json alone, the legs after the scenario plan had no dashed line."""
    import matplotlib.pyplot as plt

    kept = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    scenario, logs, plan = _inputs(3)
    # a second leg the scenario plan does not hold: back along y + 1 after it
    log = logs[0]
    leg = log.ref.copy()
    leg[100:, 1] += 1.0
    logs[0] = RobotLog(log.name, log.t, log.pose, log.cmd, leg, log.err_robot, log.err_map)
    paths = write_figures(scenario, logs, plan, tmp_path)
    fig = dict(zip((p.name for p in paths), kept))["fig12_paths.png"]
    dashed = [line for line in fig.axes[0].lines if line.get_linestyle() == "--"]
    assert any(np.array_equal(line.get_ydata(), leg[:, 1], equal_nan=True) for line in dashed)
    close("all")


def test_no_plan_figure_without_the_plan_report(tmp_path):
    """A launcher of a split graph without the planner has no plan.json: its Fig. 7 showed the map with no path and
    said "no PSO run", though the planner had run PSO."""
    scenario, logs, plan = _inputs(3)
    names = [p.name for p in write_figures(scenario, logs, {}, tmp_path)]
    assert "fig07_plan.png" not in names and "fig12_paths.png" in names
    assert not (tmp_path / "fig07_plan.png").exists()
    assert "fig07_plan.png" in [p.name for p in write_figures(scenario, logs, plan, tmp_path)]


def test_no_robot_legend_beyond_forty_robots(figures, tmp_path):
    """100 robots' legend ran off the figure in four columns (their 20 colours repeat anyway): none beyond 40."""
    from mrnav_sim.launch.report_plots import LEGEND_UP_TO

    (tmp_path / f"n{LEGEND_UP_TO + 1}").mkdir()
    many = figures(LEGEND_UP_TO + 1)
    assert many["fig12_paths.png"].axes[0].get_legend() is None
    assert many["fig07_plan.png"].axes[0].get_legend() is None
    assert figures(12)["fig12_paths.png"].axes[0].get_legend() is not None
