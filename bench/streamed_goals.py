"""Goals streamed to one robot (a followed target): planned from a smooth stop each time, against driving on.

Run: ``.venv/bin/python bench/streamed_goals.py [--goals 40] [--period 0.5] [--step 0.01] [--lead 0.3]``

The paper scene (``config/paper_three_robots.yaml``, planned once) is the running fleet. From 5 s on, robot1 is
sent a goal every ``--period`` seconds of simulated time, the first at (5.0, 0.6) m and each next one ``--step``
metres further along +x; each is planned by :class:`mrnav_planner.live.replan.LivePlanner` from the switch time
``--lead`` seconds after it (lockstep's lead), as the goal server plans it, twice on the same goals in this
process: with ``keep_moving`` off (every re-plan starts with a smooth stop, the goal server before 2026-12-17) and
on (the goal server now, for goals within ``STREAMED_S`` of each other: it drives on along its plan where it
rests near the goal). A plan is followed until the next goal's switch; printed per variant: the distance the
reference drives while the goals stream [m], where it is when the last goal comes, the last plan's arrival [s],
the re-plans that drove on, and the median and largest planning time [ms]. For comparison, the first goal alone
(no later goals): its distance over the same span. No ROS; the reference, not a simulated robot (the controller
tracks it to hundredths of a centimetre).
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_args import at_least  # noqa: E402
from mrnav_sim.model.scenario import load_scenario  # noqa: E402
from mrnav_planner.config import PlannerConfig  # noqa: E402
from mrnav_planner.live.fleet_table import FleetTable, Track  # noqa: E402
from mrnav_planner.live.replan import LivePlanner, switch_time  # noqa: E402
from mrnav_planner.planner import plan  # noqa: E402

CONFIG = HERE.parent / "config"
ROBOT = "robot1"
FIRST_GOAL = (5.0, 0.6)  # [m]
T_FIRST = 5.0  # [s] of simulated time


def _table(fleet) -> FleetTable:
    return FleetTable({r.name: Track(np.asarray(r.reference.t, float), r.reference.xy,
                                     np.asarray(r.reference.yaw, float)) for r in fleet.robots})


def _driven(track: Track, t0: float, t1: float, dt: float) -> float:
    """Distance [m] the reference covers from ``t0`` to ``t1`` [s]."""
    xy = track.samples(t0, dt, int(round((t1 - t0) / dt)) + 1)
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def stream(scn, fleet, goals: int, period: float, step, lead: float, keep_moving: bool) -> dict:
    """One variant: ``goals`` goals ``period`` [s] apart, ``step`` (2,) [m] apart, each planned from ``lead`` [s] on."""
    table, live, dt = _table(fleet), LivePlanner(scn, PlannerConfig(), seed=0), scn.sample_time
    goal, now, step = np.array(FIRST_GOAL), T_FIRST, np.asarray(step, dtype=float)
    driven, seconds, drove_on, through = 0.0, [], 0, 0
    for k in range(goals):
        got = live.replan(table, ROBOT, tuple(goal), switch_time(now, dt, lead), keep_moving=keep_moving and k > 0)
        seconds.append(got.seconds)
        drove_on += any(n.startswith("drives on") for n in got.notes)
        through += any(n.startswith("drives on") and "without stopping" in n for n in got.notes)
        table.tracks[ROBOT] = got.track
        if k < goals - 1:  # followed until the next goal comes
            driven += _driven(got.track, now, now + period, dt)
        now, goal = now + period, goal + step
    last = table.tracks[ROBOT]
    return {"driven": driven, "where": last.position(now - period), "arrival": last.end, "drove_on": drove_on, "through": through,
            "ms": [1000.0 * s for s in seconds], "track": last}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=40, help="goals sent (default 40)")
    ap.add_argument("--period", type=float, default=0.5, help="[s] of simulated time between goals (default 0.5)")
    ap.add_argument("--step", type=float, default=0.01, help="[m] from one goal to the next (default 0.01)")
    ap.add_argument("--lead", type=float, default=0.3, help="[s] from a goal to its switch (default 0.3)")
    ap.add_argument("--direction", default="heading",
                    help="the target's way [rad], or 'heading': the robot's heading where it arrives at the first goal "
                         "(a target moving on ahead of it; the default)")
    args = ap.parse_args(argv)
    for problem in (at_least("--goals", args.goals, 2), at_least("--period", args.period, 0.1),
                    at_least("--lead", args.lead, 0.1)):
        if problem:
            ap.error(problem)
    if args.direction != "heading":
        try:
            float(args.direction)
        except ValueError:
            ap.error(f"--direction: {args.direction!r} is neither an angle [rad] nor 'heading'")
    scn = load_scenario(CONFIG / "paper_three_robots.yaml")
    fleet = plan(scn, seed=0)
    span = (args.goals - 1) * args.period
    one = stream(scn, fleet, 1, args.period, (0.0, 0.0), args.lead, False)
    way = float(one["track"].yaw[-1]) if args.direction == "heading" else float(args.direction)
    step = args.step * np.array([np.cos(way), np.sin(way)])
    print(f"robot1 of {scn.name}: {args.goals} goals {args.period:g} s apart from {T_FIRST:g} s, each {args.step:g} m "
          f"on from {FIRST_GOAL} m towards {way:.2f} rad; {span:g} s of streaming")
    one["driven"] = _driven(one["track"], T_FIRST, T_FIRST + span, scn.sample_time)  # followed all the while
    one["where"] = one["track"].position(T_FIRST + span)
    rows = [("first goal alone", one),
            ("from a stop each time", stream(scn, fleet, args.goals, args.period, step, args.lead, False)),
            ("keep_moving (streamed goals)", stream(scn, fleet, args.goals, args.period, step, args.lead, True))]
    print(f"{'variant':<30} {'driven [m]':>10} {'where at the last goal [m]':>27} {'arrival [s]':>11} "
          f"{'drove on (through)':>18} {'plan ms (median / max)':>23}")
    for name, r in rows:
        x, y = r["where"]
        ms = f"{statistics.median(r['ms']):.0f} / {max(r['ms']):.0f}"
        on = f"{r['drove_on']} ({r['through']})"
        print(f"{name:<30} {r['driven']:>10.2f} {f'({x:.2f}, {y:.2f})':>27} {r['arrival']:>11.1f} {on:>18} {ms:>23}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
