"""The fleet figure (``plan --fleet-plot``): its wait labels never print over one another."""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.figures import fleet_plot
from mrnav_planner.figures.fleet_plot import label_offsets
from mrnav_planner.planner import plan
from mrnav_planner.randmaps import random_document


def _boxes(anchors, sizes, offsets):
    lo = anchors + offsets
    return np.hstack([lo, lo + sizes])


def _overlaps(boxes) -> int:
    return sum(fleet_plot._overlap(tuple(boxes[a]), tuple(boxes[b]))
               for a in range(len(boxes)) for b in range(a))


def test_labels_of_waits_at_one_place_are_set_apart_within_the_frame():
    rng = np.random.default_rng(4)
    anchors = np.array([200.0, 150.0]) + rng.normal(0.0, 3.0, (10, 2))  # ten waits within a few pixels
    sizes = np.column_stack([rng.uniform(60.0, 110.0, 10), np.full(10, 9.0)])
    frame = (0.0, 0.0, 500.0, 400.0)
    offsets = label_offsets(anchors, sizes, frame)
    boxes = _boxes(anchors, sizes, offsets)
    assert _overlaps(_boxes(anchors, sizes, np.full((10, 2), 3.0))) > 0  # printed at one offset, they would
    assert _overlaps(boxes) == 0
    assert np.all(boxes[:, :2] >= 0.0) and np.all(boxes[:, 2] <= 500.0) and np.all(boxes[:, 3] <= 400.0)
    assert tuple(offsets[0]) == (3.0, 3.0)  # the first (longest) wait keeps the nearest place


def test_a_label_that_would_leave_the_frame_goes_to_the_other_side():
    offsets = label_offsets(np.array([[495.0, 395.0]]), np.array([[80.0, 9.0]]), (0.0, 0.0, 500.0, 400.0))
    assert offsets[0, 0] < 0 and offsets[0, 1] < 0  # left of the anchor and below it


def test_the_figure_of_a_fleet_with_waits_labels_them_apart(tmp_path, monkeypatch):
    from matplotlib.text import Text

    scn = parse_scenario(random_document(3, size=7.0, robots=12, obstacles=6))
    p = plan(scn, seed=3)
    seen = []
    real = fleet_plot._label_waits

    chosen = []
    real_offsets = fleet_plot.label_offsets

    def offsets(anchors, *args, **kwargs):
        chosen.append(np.array(anchors))
        return real_offsets(anchors, *args, **kwargs)

    def keep(fig, ax, labels, inside=None):
        assert "squares: waits" in ax.get_title(), ax.get_title()
        out = real(fig, ax, labels, inside)
        fig.canvas.draw()  # as savefig draws it (the equal-aspect map's box is applied at a draw)
        renderer = fig.canvas.get_renderer()
        extents = [Text.get_window_extent(a, renderer) for a in out]  # the texts, without their lines
        # the labels were set apart at their anchors on the saved layout (anchors taken before the map's equal
        # aspect was applied were up to 33 px off: labels set apart there were drawn over one another)
        final = np.array([ax.transData.transform(a.xy) for a in out])
        assert np.allclose(chosen[-1], final, atol=0.5), np.abs(chosen[-1] - final).max()
        seen.append((labels, extents))
        return out

    monkeypatch.setattr(fleet_plot, "label_offsets", offsets)
    monkeypatch.setattr(fleet_plot, "_label_waits", keep)
    path = tmp_path / "fleet.png"
    fleet_plot.plot_fleet(scn, p, str(path))
    assert path.stat().st_size > 10_000
    (labels, extents), = seen
    assert 3 <= len(labels) <= fleet_plot.LABELLED_WAITS  # this plan's robots wait at several places
    boxes = np.array([[e.x0, e.y0, e.x1, e.y1] for e in extents])
    assert _overlaps(boxes) == 0
    grown = boxes + np.array([-1.0, -1.0, 1.0, 1.0])  # and never touching: LABEL_PAD px kept between them
    assert _overlaps(grown) == 0


def test_a_wait_names_the_robot_it_gives_way_to():
    """B stands at the origin and leaves along +x as early as A, crossing its way at x = 0.4 m, allows (as a velocity
    tuning would): leaving a second earlier it would meet A; a robot far away, or no wait, names nobody."""
    from mrnav_planner.fleet.separation import first_conflict
    from mrnav_planner.fleet.wait_reasons import waited_for

    t = np.arange(121) * 0.1
    a = np.column_stack([np.full_like(t, 0.4), -0.4 + 0.25 * t])  # crosses y = 0 at t = 1.6 s
    far = np.column_stack([np.full_like(t, 9.0), t])

    def b_leaving_at(k):
        return np.vstack([np.zeros((k + 1, 2)), np.column_stack([0.05 * np.arange(1, 41), np.zeros(40)])])

    wait = next(k for k in range(120) if first_conflict(b_leaving_at(k), [a, far], 0.35) is None)
    assert wait > 10  # B does wait for A
    b = b_leaving_at(wait)
    assert waited_for(b, [far, a], 0, wait, 0.35) == 1
    assert waited_for(b, [far], 0, wait, 0.35) is None
    assert waited_for(b, [a], wait, wait, 0.35) is None  # no wait to leave earlier
    # a wait 2.5 s longer than A needs: leaving 1 s earlier meets nobody, earlier still it meets A
    late = b_leaving_at(wait + 25)
    assert first_conflict(np.vstack([late[:wait + 25 - 10 + 1], late[wait + 26:]]), [a], 0.35) is None
    assert waited_for(late, [far, a], 0, wait + 25, 0.35) == 1
    assert waited_for(late, [far], 0, wait + 25, 0.35) is None


def test_the_fleet_figures_labels_say_whom_a_robot_waits_for(tmp_path, monkeypatch):
    scn = parse_scenario(random_document(3, size=7.0, robots=12, obstacles=6))
    p = plan(scn, seed=3)
    seen = []
    real = fleet_plot._label_waits
    monkeypatch.setattr(fleet_plot, "_label_waits", lambda fig, ax, labels, inside=None: seen.append(labels) or real(fig, ax, labels, inside))
    fleet_plot.plot_fleet(scn, p, str(tmp_path / "fleet.png"))
    (labels,) = seen
    names = {r.name for r in p.robots}
    reasons = [text.split(" for ")[1] for _x, _y, text, _c in labels if " for " in text]
    assert reasons and set(reasons) <= names, labels
    assert all(text.split(" waits ")[0] != reason for (_x, _y, text, _c), reason in
               zip([lab for lab in labels if " for " in lab[2]], reasons))  # never itself


def test_a_wide_workspace_gets_its_map_across_the_top_of_the_figure(tmp_path, monkeypatch):
    """A corridor (8 m x 3 m) beside the two time panels left most of its panel empty: its map spans the figure."""
    from pathlib import Path

    from mrnav_sim.model.scenario import load_scenario

    seen = []
    real = fleet_plot._label_waits

    def keep(fig, ax, labels, inside=None):
        seen.append((fig, ax))
        return real(fig, ax, labels, inside)

    monkeypatch.setattr(fleet_plot, "_label_waits", keep)
    for name, across in (("corridor_passing_bay.yaml", True), ("swap_two_robots.yaml", False)):
        scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / name)
        fleet_plot.plot_fleet(scn, plan(scn), str(tmp_path / "fleet.png"))
        fig, ax = seen[-1]
        map_box = ax.get_position()
        others = [a.get_position() for a in fig.axes if a is not ax]
        x0, y0, x1, y1 = scn.workspace.bounds
        assert ((x1 - x0) >= fleet_plot.WIDE * (y1 - y0)) == across, name
        if across:
            assert map_box.width > 0.8 and all(o.y1 < map_box.y0 for o in others), name  # (b), (c) below it
        else:
            assert map_box.width < 0.5 and all(o.x0 > map_box.x1 for o in others), name  # (b), (c) beside it
        # no square, so the title names none (robot2 ducks into the bay while robot1 passes; in the swap neither
        # waits; the title of a fleet with waits is checked below)
        assert ax.get_title().endswith("(o start, x goal, no waits or turns of 0.5 s or more)"), ax.get_title()
        # the legend sits beside the map, off the starts and goals at its ends
        fig.canvas.draw()
        assert not ax.get_legend().get_window_extent().overlaps(ax.get_window_extent()), name
        # a swap's two nearest-robot curves are the same: the first drawn wider, the second shows inside it
        near = [a for a in fig.axes if "nearest other robot" in a.get_title()][0]
        curves = [line for line in near.lines if len(line.get_xdata()) > 2]
        assert len(curves) == 2 and curves[0].get_linewidth() > curves[1].get_linewidth() + 1.0, name


def test_a_stop_that_turns_in_place_is_labelled_a_turn():
    assert fleet_plot.stop_label("robot5", 2.1, 0.0, "") == "robot5 waits 2.1 s"
    assert fleet_plot.stop_label("robot5", 2.1, 2.0, "") == "robot5 turns in place 2.1 s"
    assert fleet_plot.stop_label("robot5", 6.0, 2.0, " for robot1") == "robot5 turns 2.0 s, waits 4.0 s for robot1"
    # a turn with no wait beside it has no wait to give a reason for ("waits 0.0 s for robot1" said nothing)
    assert fleet_plot.stop_label("robot5", 2.0, 2.0, " for robot1") == "robot5 turns in place 2.0 s"
    # the turn_in_place scenario: robot1 starts facing backwards and turns first; its label says so
    from mrnav_sim.model.scenario import load_scenario
    from conftest import REPO

    scn = load_scenario(REPO / "config" / "turn_in_place.yaml")
    p = plan(scn)
    yaws = fleet_plot._yaws_from_t0(p, scn.sample_time)
    motions = fleet_plot._from_t0(p, scn.sample_time)
    first = next(i for i, r in enumerate(p.robots) if r.name == "robot1")
    x, y, secs, k, j = fleet_plot._stops(motions[first], scn.sample_time)[0]
    turning = float(np.count_nonzero(np.abs(np.diff(yaws[first][k:j + 1])) > 1e-6)) * scn.sample_time
    assert k == 0 and turning > 1.0 and abs(yaws[first][j] - yaws[first][0]) > 2.5  # about pi, at the start


def test_every_robot_of_a_forty_robot_fleet_has_its_own_colour_and_the_pillars_rings_are_named(tmp_path,
                                                                                              monkeypatch):
    """tab20 alone gave robots 1 and 21 one colour; the dashed ring round each pillar (radius + clearance) was in no
    legend."""
    from mrnav_sim.launch.report_plots import robot_colors
    from mrnav_sim.model.scenario import parse_scenario

    for n in (3, 10, 24, 40, 60):
        colours = robot_colors(n)
        assert len(colours) == n and len(set(colours)) == n, n
    seen = []
    real = fleet_plot._label_waits
    monkeypatch.setattr(fleet_plot, "_label_waits", lambda fig, ax, labels, inside=None: (seen.append(ax),
                                                                                         real(fig, ax, labels, inside)))
    robots = [{"name": f"r{i:02d}", "start": [0.5 + 0.5 * (i % 20), 0.5 + 5.0 * (i // 20)],
               "goal": [0.5 + 0.5 * (i % 20), 2.5 + 5.0 * (i // 20)]} for i in range(40)]
    scn = parse_scenario({"name": "forty", "workspace": {"xmin": 0, "ymin": 0, "xmax": 10.5, "ymax": 8.5},
                          "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0},
                          "clearance": 0.05, "nominal_speed": 0.3, "robots": robots,
                          "obstacles": [{"type": "circle", "center": [10.2, 4.2], "radius": 0.2}]})
    fleet_plot.plot_fleet(scn, plan(scn), str(tmp_path / "fleet.png"))
    ax = seen[-1]
    paths = [line for line in ax.lines if line.get_label() in {r["name"] for r in robots}]
    assert len(paths) == 40 and len({line.get_color() for line in paths}) == 40
    names = [t.get_text() for t in ax.get_legend().get_texts()]
    assert names[:40] == [r["name"] for r in robots] and names[40:] == ["obstacle + radius\n+ clearance"]


def test_a_turn_in_place_at_the_goal_is_marked_and_labelled(tmp_path, monkeypatch):
    # config/turn_in_place.yaml: robot1 ends with a turn to its goal yaw after its last motion (not a stop before
    # its goal): the figure marks it, labels it "at its goal", and its title does not say "no waits"
    from pathlib import Path

    from mrnav_sim.model.scenario import load_scenario

    scn = load_scenario(Path(__file__).resolve().parents[1] / "config" / "turn_in_place.yaml")
    p = plan(scn)
    dt = scn.sample_time
    motions, yaws = fleet_plot._from_t0(p, dt), fleet_plot._yaws_from_t0(p, dt)
    turns = [fleet_plot.goal_turn(m, y, dt) for m, y in zip(motions, yaws)]
    assert turns[0] is not None, "robot1 turns at its goal"
    x, y, secs, k, j = turns[0]
    assert np.allclose((x, y), scn.robots[0].goal) and secs >= 0.5
    assert not np.any(np.hypot(*np.diff(motions[0][k:], axis=0).T) > 1e-9)  # it no longer moves
    assert abs(yaws[0][j] - yaws[0][-1]) < 1e-9 and abs(yaws[0][j - 1] - yaws[0][j]) > 1e-6  # the last change
    seen = []
    real = fleet_plot._label_waits

    def keep(fig, ax, labels, inside=None):
        seen.append((ax.get_title(), labels))
        return real(fig, ax, labels, inside)

    monkeypatch.setattr(fleet_plot, "_label_waits", keep)
    fleet_plot.plot_fleet(scn, p, str(tmp_path / "fleet.png"))
    ((title, labels),) = seen
    assert "turns in place" in title and "no waits" not in title, title
    assert any(text.startswith("robot1 turns in place") and text.endswith("at its goal") for *_xy, text, _c in labels)


def test_a_fleet_whose_robots_never_come_near_says_so_in_its_separation_panel(tmp_path, monkeypatch):
    """Two robots far apart all along: every nearest-robot curve lies above panel (c)'s cut, which then says that no
    two robots come within it and how near the nearest two do (an empty panel looked like missing data); a fleet
    whose robots pass near each other has no such note."""
    from mrnav_sim.model.scenario import parse_scenario

    seen = []
    real = fleet_plot._label_waits

    def keep(fig, ax, labels, inside=None):
        seen.append(fig)
        return real(fig, ax, labels, inside)

    monkeypatch.setattr(fleet_plot, "_label_waits", keep)
    doc = {"name": "far-apart", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 6.0, "ymax": 6.0},
           "robots": [{"name": "a", "start": [0.5, 0.5], "goal": [5.5, 0.5]},
                      {"name": "b", "start": [0.5, 5.5], "goal": [5.5, 5.5]}]}
    for robots, noted in ((doc["robots"], True), ([doc["robots"][0], {"name": "b", "start": [5.5, 1.0],
                                                                        "goal": [0.5, 1.0]}], False)):
        scn = parse_scenario(dict(doc, robots=robots))
        fleet_plot.plot_fleet(scn, plan(scn), str(tmp_path / "fleet.png"))
        near = [a for a in seen[-1].axes if "nearest other robot" in a.get_title()][0]
        texts = [t.get_text() for t in near.texts]
        if noted:
            assert len(texts) == 1 and texts[0].startswith("no two robots come within") and "5.00 m apart" in texts[0]
        else:
            assert not texts, texts


def test_rectangles_are_outlined_grown_by_radius_and_clearance_as_pillars_are(tmp_path):
    """A robot's centre keeps radius + clearance from every obstacle: the figures dash that outline round a rectangle
    too (it was drawn round circles only), rounded at its corners, and the legend names it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mrnav_sim.launch.report_plots import draw_workspace, grown_outline
    from mrnav_sim.model.geometry import Rectangle

    box = Rectangle.from_corners((2.0, 1.0), (4.0, 2.0))
    x, y, d = grown_outline(box, 0.2)
    row = d[int(np.argmin(np.abs(y - 1.5)))]  # along y = 1.5: crosses 0.2 m at x = 1.8 and x = 4.2
    crossings = x[:-1][np.diff(np.sign(row - 0.2)) != 0]
    step = x[1] - x[0]
    assert len(crossings) == 2 and np.allclose(crossings, [1.8, 4.2], atol=step)
    corner = d[int(np.argmin(np.abs(y - 2.1414))), int(np.argmin(np.abs(x - 4.1414)))]
    assert corner == pytest.approx(0.2, abs=2 * step)  # rounded: the corner's disc, not a square corner
    scn = parse_scenario({"name": "boxes", "workspace": {"xmin": 0, "ymin": 0, "xmax": 6, "ymax": 3},
                          "obstacles": [{"type": "rectangle", "min": [2.0, 1.0], "max": [4.0, 2.0]}],
                          "robots": [{"name": "a", "start": [0.5, 0.5], "goal": [5.5, 2.5]}]})
    fig, ax = plt.subplots()
    draw_workspace(ax, scn)
    assert len(ax.collections) == 1  # the dashed contour
    plt.close(fig)
    seen = []
    real = fleet_plot._label_waits
    try:
        fleet_plot._label_waits = lambda fig, ax, labels, inside=None: (seen.append(ax), real(fig, ax, labels, inside))
        fleet_plot.plot_fleet(scn, plan(scn), str(tmp_path / "boxes.png"))
    finally:
        fleet_plot._label_waits = real
    assert [t.get_text() for t in seen[-1].get_legend().get_texts()] == ["a", "obstacle + radius\n+ clearance"]


def test_a_crowds_separation_panel_draws_the_fleets_nearest_two_over_grey_curves_and_names_the_closest_pass(
        tmp_path, monkeypatch):
    """Beyond CROWD robots the per-robot curves of panel (c) are thin and grey and the fleet's nearest two robots'
    distance is drawn in black over them (24 coloured curves were a tangle); in every fleet the closest pass is
    marked, naming the two robots, their distance (the least of every sample's) and when."""
    seen = []
    real = fleet_plot._label_waits
    monkeypatch.setattr(fleet_plot, "_label_waits", lambda fig, ax, labels, inside=None: (seen.append(fig),
                                                                                         real(fig, ax, labels, inside)))
    n = fleet_plot.CROWD + 2
    # robots in two facing rows swap rows; r00 and r01 start nearest (0.5 m apart in a row)
    robots = [{"name": f"r{i:02d}", "start": [0.5 + 0.6 * (i // 2), 0.5 + 2.5 * (i % 2)],
               "goal": [0.5 + 0.6 * (i // 2), 3.0 - 2.5 * (i % 2)]} for i in range(n)]
    scn = parse_scenario({"name": "crowd", "workspace": {"xmin": 0, "ymin": 0, "xmax": 4.5, "ymax": 3.5},
                          "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0},
                          "clearance": 0.05, "nominal_speed": 0.3, "robots": robots})
    p = plan(scn)
    fleet_plot.plot_fleet(scn, p, str(tmp_path / "fleet.png"))
    near = [a for a in seen[-1].axes if "nearest other robot" in a.get_title()][0]
    curves = [line for line in near.lines if len(line.get_xdata()) > 2]
    assert len(curves) == n + 1
    assert all(c.get_color() == "0.78" for c in curves[:n]), "each robot's curve grey"
    black = curves[-1]
    assert black.get_color() == "k" and black.get_label().startswith("the fleet's nearest two robots")
    assert np.allclose(black.get_ydata(), np.min(np.vstack([c.get_ydata() for c in curves[:n]]), axis=0))
    mark = [line for line in near.lines if line.get_label().startswith("closest: ")]
    assert len(mark) == 1
    d = float(black.get_ydata().min())
    assert float(mark[0].get_ydata()[0]) == pytest.approx(d) and f"{d:.3f} m at " in mark[0].get_label()
    # the two named are that far apart at that time, in the plan's own references
    a, b = mark[0].get_label().split("closest: ")[1].split(",")[0].split(" and ")
    k = int(round(float(mark[0].get_xdata()[0]) / scn.sample_time))

    def at(name):
        r = p.robot(name)
        k0 = int(round(r.reference.t[0] / scn.sample_time))
        return r.reference.xy[min(max(k - k0, 0), len(r.reference.xy) - 1)]
    assert np.linalg.norm(at(a) - at(b)) == pytest.approx(d, abs=1e-9)
