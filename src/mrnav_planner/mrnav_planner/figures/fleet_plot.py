"""Figure of a coordinated fleet plan: who drives where, who waits where and for how long, and how close.

Three panels: (a) the paths over the obstacles, with a marker where a robot stands still before its
goal or turns in place at it (size grows with the wait; the longest labelled with their seconds and the robot waited for,
:mod:`mrnav_planner.fleet.wait_reasons`); (b) the space-time view, distance travelled
along its own path over time per robot (flat stretches are waits); (c) every robot's distance to
its nearest neighbour over time, against the required 2 radii + clearance (beyond CROWD robots thin and grey, the
fleet's nearest two in black), the closest pass marked.

matplotlib is imported lazily with the Agg backend; no core module imports this one.
"""
from __future__ import annotations

import math

import numpy as np

from mrnav_sim.launch.report_plots import draw_workspace, robot_colors
from mrnav_sim.model.scenario import Scenario

from mrnav_planner.fleet.wait_reasons import stops, waited_for
from mrnav_planner.planner import Plan


def _from_t0(plan: Plan, dt: float) -> list:
    out = []
    for r in plan.robots:
        k0 = int(round(r.reference.t[0] / dt))
        out.append(np.vstack([np.repeat(r.reference.xy[:1], k0, axis=0), r.reference.xy]))
    return out


def _yaws_from_t0(plan: Plan, dt: float) -> list:
    """Each robot's reference headings (K,) [rad] from t = 0, as :func:`_from_t0` its positions (unwrapped)."""
    out = []
    for r in plan.robots:
        k0 = int(round(r.reference.t[0] / dt))
        yaw = np.unwrap(np.asarray(r.reference.yaw, dtype=float))
        out.append(np.concatenate([np.repeat(yaw[:1], k0), yaw]))
    return out


def stop_label(name: str, secs: float, turning: float, reason: str) -> str:
    """The label of a stop of ``secs`` [s] of which ``turning`` [s] turn in place: a wait, a turn, or both."""
    if turning <= 0.0:
        return f"{name} waits {secs:.1f} s{reason}"
    if secs - turning < 0.05 or (secs - turning < 0.5 and not reason):  # (a stop's shortest wait, see _stops)
        return f"{name} turns in place {secs:.1f} s"  # (no wait to give a reason for)
    return f"{name} turns {turning:.1f} s, waits {secs - turning:.1f} s{reason}"


def _stops(xy: np.ndarray, dt: float, min_wait: float = 0.5) -> list:
    """(x, y, seconds, first sample, last sample) of every stop of at least ``min_wait`` [s] before the last motion
    (start included; :func:`.wait_reasons.stops`)."""
    return [(float(xy[k, 0]), float(xy[k, 1]), (j - k) * dt, k, j) for k, j in stops(xy, dt, min_wait)]


def goal_turn(xy: np.ndarray, yaw: np.ndarray, dt: float, min_wait: float = 0.5) -> "tuple | None":
    """(x, y, seconds, first sample, last sample) of the turn in place at the end of ``xy`` (K, 2) [m] (headings
    ``yaw`` (K,) [rad]): from the last motion to the last change of heading, when it lasts ``min_wait`` [s] or more
    (a goal yaw's final turn); None otherwise."""
    moving = np.hypot(*np.diff(xy, axis=0).T) > 1e-9
    k = int(np.flatnonzero(moving)[-1]) + 1 if moving.any() else 0
    turning = np.flatnonzero(np.abs(np.diff(yaw[k:])) > 1e-6)
    if not len(turning):
        return None
    j = k + int(turning[-1]) + 1
    secs = (j - k) * dt
    return (float(xy[k, 0]), float(xy[k, 1]), secs, k, j) if secs >= min_wait else None


def _stops_and_turns(xy: np.ndarray, yaw: np.ndarray, dt: float, min_wait: float = 0.5) -> list:
    """:func:`_stops` and the :func:`goal_turn` of one robot, in time order."""
    turn = goal_turn(xy, yaw, dt, min_wait)
    return _stops(xy, dt, min_wait) + ([turn] if turn is not None else [])


LABELLED_WAITS = 10
"""Waits that get a text label in panel (a), the longest first (the others are marked by their square only)."""


def _overlap(a: tuple, b: tuple) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _overlap_area(a: tuple, b: tuple) -> float:
    return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))


def label_offsets(anchors: np.ndarray, sizes: np.ndarray, bounds: tuple, gap: float = 3.0,
                  lines: int = 24) -> np.ndarray:
    """Offsets (N, 2) [px] of N text labels' lower-left corners from their anchors (N, 2) [px], chosen in turn
    (the first label first): the first candidate whose box (``sizes`` (N, 2): width, height [px]) overlaps no
    label placed before it and stays within ``bounds`` (x0, y0, x1, y1) [px]. Candidates, nearest first:
    ``gap`` right of the anchor or left of it, above it or below it, then up to ``lines`` label heights further
    up or down; a label with no free candidate takes the one inside ``bounds`` that overlaps the labels placed
    before it least (by area; the first, right and above, when none is inside)."""
    anchors = np.asarray(anchors, dtype=float).reshape(-1, 2)
    sizes = np.asarray(sizes, dtype=float).reshape(-1, 2)
    out = np.zeros_like(anchors)
    boxes: list = []
    for n, ((x, y), (w, h)) in enumerate(zip(anchors, sizes)):
        candidates = [(ox, oy) for k in range(lines + 1) for ox in (gap, -w - gap)
                      for oy in (gap + k * (h + 1.0), -h - gap - k * (h + 1.0))]
        chosen, least = candidates[0], math.inf
        for ox, oy in candidates:
            box = (x + ox, y + oy, x + ox + w, y + oy + h)
            if not (box[0] >= bounds[0] and box[1] >= bounds[1] and box[2] <= bounds[2] and box[3] <= bounds[3]):
                continue
            covered = sum(_overlap_area(box, b) for b in boxes)
            if covered < least:
                chosen, least = (ox, oy), covered
                if covered == 0.0:
                    break
        out[n] = chosen
        boxes.append((x + chosen[0], y + chosen[1], x + chosen[0] + w, y + chosen[1] + h))
    return out


LABEL_PAD = 7.0  # [px] kept free beside each wait label (so two labels never read as one line)
WIDE = 2.0  # a workspace at least this many times wider than high gets its map across the top of the figure
FIGURE_DPI = 110  # [dots per inch] of the saved figure (and of its layout, where the labels are placed)
CROWD = 10  # robots: beyond this many, panel (c) draws each robot's curve thin and grey, the fleet's nearest two in black


def _label_waits(fig, ax, labels: list, inside: tuple = None) -> list:
    """Write the wait labels [(x, y, text, colour)] (data coordinates, the longest wait first) into ``ax`` where
    they overlap no other label, ``LABEL_PAD`` apart (:func:`label_offsets`, on the figure's final layout), within
    ``inside`` (xmin, ymin, xmax, ymax) [m] (the workspace; default the axes' frame), with a thin line back to the
    wait when a label had to move away from it; returns the annotations."""
    fig.canvas.draw()  # the layout as saved: tight_layout leaves the equal-aspect map's box to the next draw
    renderer = fig.canvas.get_renderer()
    sizes, anchors = [], []
    for x, y, text, _c in labels:
        probe = ax.text(x, y, text, fontsize=7)
        box = probe.get_window_extent(renderer)
        probe.remove()
        sizes.append((box.width + LABEL_PAD, box.height + LABEL_PAD))
        anchors.append(ax.transData.transform((x, y)))
    frame = ax.get_window_extent(renderer)
    bounds = (frame.x0, frame.y0, frame.x1, frame.y1)
    if inside is not None:
        (x0, y0), (x1, y1) = ax.transData.transform([inside[:2], inside[2:]])
        bounds = (max(x0, frame.x0), max(y0, frame.y0), min(x1, frame.x1), min(y1, frame.y1))
    offsets = label_offsets(np.array(anchors), np.array(sizes), bounds)
    out = []
    for (x, y, text, c), (ox, oy), (w, h) in zip(labels, offsets, sizes):
        far = abs(oy) > 2 * h or ox < 0
        out.append(ax.annotate(text, (x, y), fontsize=7, xytext=(ox * 72.0 / fig.dpi, oy * 72.0 / fig.dpi),
                               textcoords="offset points", ha="left", va="bottom",
                               bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.7),
                               arrowprops=dict(arrowstyle="-", lw=0.6, color=c, shrinkA=0, shrinkB=2)
                               if far else None))
    return out


def plot_fleet(scenario: Scenario, plan: Plan, path: str) -> None:
    """Write the three-panel figure to ``path`` (PNG, PDF or SVG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dt = scenario.sample_time
    need = 2 * scenario.robot.radius + scenario.clearance
    motions = _from_t0(plan, dt)
    yaws = _yaws_from_t0(plan, dt)
    x0, y0, x1, y1 = scenario.workspace.bounds
    # laid out at the dpi it is saved at: labels placed in pixels
    if x1 - x0 >= WIDE * (y1 - y0):  # a wide workspace (a corridor): its map across the top, (b) and (c) below
        map_h = float(np.clip(13.0 * (y1 - y0) / (x1 - x0), 1.5, 4.5)) + 0.9  # [in], with its title and axis
        fig = plt.figure(figsize=(14, map_h + 3.8), dpi=FIGURE_DPI)
        grid = fig.add_gridspec(2, 2, height_ratios=[map_h, 3.8])
        ax = fig.add_subplot(grid[0, :])
        bx = fig.add_subplot(grid[1, 0])
        cx = fig.add_subplot(grid[1, 1], sharex=bx)
    else:
        fig = plt.figure(figsize=(14, 6.2), dpi=FIGURE_DPI)
        ax = fig.add_subplot(1, 2, 1)
        bx = fig.add_subplot(2, 2, 2)
        cx = fig.add_subplot(2, 2, 4, sharex=bx)
    draw_workspace(ax, scenario)
    n = len(plan.robots)
    # up to 10 robots the default cycle, then tab20's pairs, tab20b's and tab20c's (a colour repeated only beyond 60)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"] if n <= 10 else robot_colors(n)
    # (b) and (c): the first robots' curves drawn widest, so that a curve another one covers (the two robots of a
    # swap have the same nearest-robot distance, often the same progress) shows as a rim round it
    widths = np.linspace(2.8, 1.0, n) if 1 < n <= 10 else np.full(n, 1.0)
    h = max(len(m) for m in motions)
    t = np.arange(h) * dt
    pos = np.stack([m[np.minimum(np.arange(h), len(m) - 1)] for m in motions], axis=1)  # (h, n, 2)
    every = sorted(((secs, i, x, y) for i, m in enumerate(motions) for x, y, secs, _k, _j
                    in _stops_and_turns(m, yaws[i], dt)), reverse=True)
    labelled = {(i, x, y): k for k, (secs, i, x, y) in enumerate(every[:LABELLED_WAITS])}  # the longest get a label
    labels: list = [None] * len(labelled)
    closest = math.inf  # [m] the nearest two robots' distance, over the whole plan
    crowd = n > CROWD  # (c): each robot's curve thin and grey, the fleet's nearest two in black over them
    nearest = np.full(h, math.inf)  # [m] at each sample, the nearest two robots' distance
    pair = np.zeros((h, 2), dtype=int)  # and which two
    for i, (r, m) in enumerate(zip(plan.robots, motions)):
        c = colors[i % len(colors)]
        ax.plot(m[:, 0], m[:, 1], color=c, lw=1.6, label=r.name)
        ax.plot(*m[0], "o", mfc="none", mec=c, ms=9, mew=1.5)  # hollow: a goal on another's start shows inside
        ax.plot(*m[-1], "x", color=c, ms=7, mew=2)
        for x, y, secs, k, j in _stops_and_turns(m, yaws[i], dt):
            ax.plot(x, y, "s", color=c, ms=6 + min(secs, 30) / 2, alpha=0.5)
            if (i, x, y) in labelled:
                rest = [o for q, o in enumerate(motions) if q != i]
                at_goal = j >= len(m) - 1 or not np.any(np.hypot(*np.diff(m[k:], axis=0).T) > 1e-9)
                other = None if at_goal else waited_for(m, rest, k, j, need, lead=int(round(1.0 / dt)))
                names = [o.name for q, o in enumerate(plan.robots) if q != i]
                reason = f" for {names[other]}" if other is not None else ""
                turning = float(np.count_nonzero(np.abs(np.diff(yaws[i][k:j + 1])) > 1e-6)) * dt
                text = stop_label(r.name, secs, turning, reason) + (" at its goal" if at_goal else "")
                labels[labelled[(i, x, y)]] = (x, y, text, c)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos[:, i], axis=0).T))])
        bx.plot(t, s, color=c, lw=widths[i])
        others = np.delete(pos, i, axis=1)
        if others.shape[1]:
            gaps = np.hypot(*(others - pos[:, i:i + 1]).transpose(2, 0, 1))  # (h, n - 1)
            near = np.min(gaps, axis=1)
            cx.plot(t, near, color="0.78" if crowd else c, lw=0.6 if crowd else widths[i])
            closest = min(closest, float(near.min()))
            nearer = near < nearest
            nearest[nearer] = near[nearer]
            j = np.argmin(gaps, axis=1)
            pair[nearer] = np.stack([np.full(h, i), j + (j >= i)], axis=1)[nearer]
    if n > 1:
        if crowd:
            cx.plot(t, nearest, color="k", lw=1.4, label="the fleet's nearest two robots (grey: each robot)")
        k = int(np.argmin(nearest))
        a, b = (plan.robots[q].name for q in pair[k])
        cx.plot(t[k], nearest[k], "v", color="C3", ms=7, label=f"closest: {a} and {b}, {nearest[k]:.3f} m at "
                                                               f"{t[k]:.1f} s")
    cx.axhline(need, color="k", ls="--", lw=1, label=f"2 radii + clearance = {need:.2f} m")
    cx.axhline(2 * scenario.robot.radius, color="r", ls=":", lw=1, label="contact (2 radii)")
    more = f", the {LABELLED_WAITS} longest labelled" if len(every) > LABELLED_WAITS else ""
    stood = [_stops_and_turns(m, yaws[i], dt) for i, m in enumerate(motions)]
    turned = any(goal_turn(m, yaws[i], dt) is not None or any(
        np.any(np.abs(np.diff(yaws[i][k:j + 1])) > 1e-6) for _x, _y, _s, k, j in _stops(m, dt))
        for i, m in enumerate(motions))
    what = "waits and turns in place" if turned else "waits"
    squares = f", squares: {what}{more}" if any(stood) else ", no waits or turns of 0.5 s or more"
    ax.set_title(f"(a) {scenario.name}: paths (o start, x goal{squares})", fontsize=10)
    if n <= 40:  # beside the map, off the starts and goals (inside, it covered a corridor's end markers)
        handles, names = ax.get_legend_handles_labels()
        if scenario.obstacles[:scenario.map_from]:  # draw_workspace's grown outlines
            from matplotlib.lines import Line2D

            handles.append(Line2D([], [], ls="--", lw=0.6, color="0.4"))
            names.append("obstacle + radius\n+ clearance")
        ax.legend(handles, names, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  ncol=1 + (n - 1) // 20)
    bx.set_ylabel("distance along own path [m]")
    bx.set_title("(b) space-time view: flat = waiting", fontsize=10)
    top = max(3 * need, 1.0)
    cx.set_xlabel("time [s]")
    cx.set_ylabel("nearest other robot [m]")
    cx.set_title(f"(c) distance to the nearest other robot (cut at {top:.2f} m: the near passes)", fontsize=10)
    cx.set_ylim(0, top)
    if n > 1 and closest > top:  # every curve above the cut: say so, else the panel looks as if its data were missing
        cx.text(0.5, 0.6, f"no two robots come within {top:.2f} m\n(the nearest two: {closest:.2f} m apart)",
                transform=cx.transAxes, ha="center", va="center", fontsize=9, color="0.3")
    cx.legend(fontsize=7, loc="lower right", framealpha=0.9)  # (the near passes are near the bottom line only)
    fig.tight_layout()
    _label_waits(fig, ax, labels, tuple(scenario.workspace.bounds))  # on the final layout: placed in pixels
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)
