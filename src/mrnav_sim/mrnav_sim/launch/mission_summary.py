"""The summary the launcher prints at a mission's end: a table per robot (and per task), the run's figures, its
notes and its verdict, as lines of text from ``metrics.json``'s dictionary (:mod:`.metrics`). Pure: no ROS."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping, Optional, Sequence

from mrnav_sim.launch.metrics import ARRIVAL_TOLERANCE


def table_lines(rows: Sequence[Sequence[str]]) -> list[str]:
    """``rows`` (the first one the header) as lines with columns padded to their widest cell, a rule under the
    header and an empty line before."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    out = [""]
    for j, row in enumerate(rows):
        out.append("  ".join(c.ljust(w) for c, w in zip(row, widths)))
        if j == 0:
            out.append("  ".join("-" * w for w in widths))
    return out


def _cm(x: Optional[float]) -> str:
    return "-" if x is None else f"{100 * x:.2f} cm"


def summary_lines(m: Mapping, delays: Mapping[str, Optional[float]], notes: Sequence[str],
                  failures: Mapping[str, str], out: Path, plots: bool = True, bag: bool = True) -> list[str]:
    """The end-of-mission summary of the metrics ``m`` (``metrics.json``'s content), with each robot's planned
    start delay [s] from ``delays`` (by name; None or missing: "-"), the launcher's ``notes`` and ``failures``
    (who: why), and where the results are (``out``; figures with ``plots``, the bag with ``bag``)."""
    # the final heading error, where some goal has a yaw (a column added after the others: it reads the same)
    yaw_goals = any(r.get("final_yaw_error_rad") is not None for r in m["robots"])
    rows = [("robot", "reached", "final err", "max|ex|", "max|ey|", "max|eyaw|", "length", "plan time",
             "delay", "max wheel", "missed") + (("final yaw err",) if yaw_goals else ())]
    # robots whose controllers reported the goal reached (on the odometry) whose true pose never settled within the
    # arrival tolerance of it (a drifting odometry): said so, not a bare "not every robot arrived" beside
    # "MISSION COMPLETE"
    believed = [r for r in m["robots"] if r["reached_goal"] and "arrival_time_s" in r and r["arrival_time_s"] is None
                and r.get("served_goal_result") != "canceled"]
    for r in m["robots"]:
        yaw_err = r.get("final_yaw_error_rad")
        # a robot whose last goal served was canceled stands where it stopped, which it "reached": say canceled
        reached = ("yes (odom)" if r in believed else "yes") if r["reached_goal"] else "NO"
        if r.get("served_goal_result") == "canceled":
            reached = "canceled"
        rows.append((r["name"], reached, _cm(r["final_position_error_m"]),
                     _cm(r["max_abs_error_x_m"]), _cm(r["max_abs_error_y_m"]),
                     "-" if r["max_abs_error_yaw_rad"] is None else f"{r['max_abs_error_yaw_rad']:.4f} rad",
                     "-" if r["path_length_m"] is None else f"{r['path_length_m']:.2f} m",
                     "-" if r["planning_time_s"] is None else f"{1000 * r['planning_time_s']:.0f} ms",
                     "-" if delays.get(r["name"]) is None else f"{delays[r['name']]:.1f} s",
                     f"{r['max_abs_wheel_speed_mps']:.3f} m/s", str(r["missed_deadlines"]))
                    + (("-" if yaw_err is None else f"{round(yaw_err, 4) + 0.0:.4f} rad",) if yaw_goals else ()))
    if failures and not m["sim_time_s"] and not any(r["reached_goal"] for r in m["robots"]):
        # the mission never started (a failed plan, a graph not ready): a table of dashes says nothing
        lines = [f"\nno simulation step ran: none of the {len(m['robots'])} robot(s) moved (why: MISSION FAILED below)"]
    else:
        lines = table_lines(rows)
    if m.get("tasks"):
        rows = [("task", "robot", "goal", "result", "started", "arrival", "final err")]
        for t in m["tasks"]:
            yaw = f", {t['yaw']:.2f} rad" if t.get("yaw") is not None else ""
            rows.append((str(t["index"]), t["robot"], f"({t['goal'][0]:.2f}, {t['goal'][1]:.2f}{yaw})", t["result"],
                         "-" if t["started_s"] is None else f"{t['started_s']:.1f} s",
                         "-" if t["arrival_s"] is None else f"{t['arrival_s']:.1f} s",
                         _cm(t["final_position_error_m"])))
        lines += table_lines(rows)
    sep = m["min_robot_separation_m"]
    clear = m["min_obstacle_clearance_m"]
    rtf = m["real_time_factor"]
    lines.append(f"\nsimulated {m['sim_time_s']:.1f} s in {m['wall_time_s']:.1f} s wall"
                 + (f" (x{rtf:.1f} real time)" if rtf else "")
                 + (f" (of it {paused:.1f} s paused)" if (paused := m.get("paused_wall_time_s") or 0.0) >= 0.05 else "")
                 + f"; min robot separation {'-' if sep is None else f'{sep:.3f} m'}"
                 + f", min obstacle clearance {'-' if clear is None else f'{clear:.3f} m'}"
                 + f", collisions {len(m['collisions'])}")
    # the plan's time, where every robot was measured against the scenario plan (its planning times add up to it)
    plan_s = [r.get("planning_time_s") for r in m["robots"]]
    planned = f"; planned in {sum(plan_s):.2f} s" if plan_s and None not in plan_s else ""
    if m.get("makespan_s") is not None:
        lines.append(f"makespan {m['makespan_s']:.1f} s (last arrival), sum of costs {m['sum_of_costs_s']:.1f} s "
                     f"(sum of arrival times){planned}")
    else:
        lines.append("makespan -, sum of costs -: not every robot arrived"
                     + (f" (within {100 * ARRIVAL_TOLERANCE:g} cm of its goal, true pose)" if believed else ""))
    if believed:  # the controllers judge their goals on the odometry, the arrival times on the true pose
        one = len(believed) == 1
        errs = ", ".join(_cm(r["final_position_error_m"]) for r in believed)
        drift = max((r.get("max_odom_drift_m") or 0.0) for r in believed)
        lines.append(f"note: {names_text([r['name'] for r in believed])} reported {'its goal' if one else 'their goals'} "
                     f"reached on the odometry, but {'ends' if one else 'end'} {errs} from {'it' if one else 'them'} "
                     f"in the true pose, beyond the {100 * ARRIVAL_TOLERANCE:g} cm the arrival times are measured at"
                     + (f" (odometry drift, up to {_cm(drift)})" if drift > 0 else ""))
    lines += [f"note: {note}" for note in notes]
    if failures:
        lines.append("MISSION FAILED:")
        lines += [f"  {item}" for item in by_reason(failures)]
    else:
        ended = {r["name"]: r.get("served_goal_result") for r in m["robots"]}
        short = [n for n, how in ended.items() if how in ("canceled", "aborted", "rejected")]
        if short:  # they stand where their last plan ends, not at the goal last sent to them
            hows = " or ".join(dict.fromkeys(ended[n] for n in short))
            lines.append(f"MISSION COMPLETE: every robot reached the end of its last plan with no collision (the last "
                         f"goal served to {', '.join(short)} was not reached: {hows})")
        elif believed:
            lines.append("MISSION COMPLETE: every robot reached its goal with no collision, as its odometry saw it "
                         f"({names_text([r['name'] for r in believed])}: beyond {100 * ARRIVAL_TOLERANCE:g} cm in the "
                         "true pose, see the note above)")
        else:
            lines.append("MISSION COMPLETE: every robot reached its goal with no collision")
    files = ["metrics.json", "<robot>.csv"] + (["figures"] if plots else []) + (["bag/"] if bag else [])
    lines.append(f"results in {out}/ ({', '.join(files + ['logs/'])})")
    return lines


SHOWN_NAMES = 12
"""Names (or runs of numbered names) a summary line lists before "... and N more"."""
_NUMBERED = re.compile(r"^(.*?)(\d+)$")


def by_reason(failures: dict) -> list:
    """``failures`` ({robot or node: reason}) as ``"names: reason"`` items, the robots that failed for the very same
    reason in one item (``"dock1, dock2 (each): ..."``: a fleet that never started, not one reason per robot)."""
    grouped: dict = {}
    for who, why in failures.items():
        grouped.setdefault(why, []).append(who)
    return [f"{names_text(who)}{' (each)' if len(who) > 1 else ''}: {why}" for why, who in grouped.items()]


def names_text(names: list) -> str:
    """``names`` joined by commas, runs of consecutive numbers of one prefix as ranges ("task 383 to task 9999", not
    9617 names on one line of 105 kB), at most :data:`SHOWN_NAMES` items, then how many more names there are."""
    items: list = []  # [prefix, first, last, text of first, text of last] or a plain name
    for name in names:
        m = _NUMBERED.match(str(name))
        last = items[-1] if items and isinstance(items[-1], list) else None
        if m and last is not None and last[0] == m.group(1) and int(m.group(2)) == last[2] + 1:
            last[2], last[4] = int(m.group(2)), str(name)
        elif m:
            items.append([m.group(1), int(m.group(2)), int(m.group(2)), str(name), str(name)])
        else:
            items.append(str(name))
    texts = [it if isinstance(it, str) else it[3] if it[1] == it[2] else f"{it[3]}, {it[4]}" if it[2] == it[1] + 1
             else f"{it[3]} to {it[4]}" for it in items]
    if len(texts) <= SHOWN_NAMES:
        return ", ".join(texts)
    shown = items[:SHOWN_NAMES]
    count = sum(1 if isinstance(it, str) else it[2] - it[1] + 1 for it in shown)
    return f"{', '.join(texts[:SHOWN_NAMES])} ... and {len(names) - count} more"
