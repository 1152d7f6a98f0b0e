"""Fleet coordination benchmark: the space-time planner, the former start-delay planner and ORCA, side by side.

Run: ``.venv/bin/python bench/fleet.py [--only NAME ...] [--no-orca] [--scale] [--delays-up-to N] [--more-rooms |
--swaps]``

Families (bench/fleet_scenes.py, fixed seeds): antipodal circle swaps of 4, 8, 16, 32 robots (open
and with a central pillar), rotations, corridors 0.8 to 1.2 m wide with and without a bay,
four-way junctions, random 10 m x 10 m rooms with 10, 25 and 50 robots and 5 to 15 obstacles (a row per
room size, and the rooms of every size together: one family of the issue's list, ``fleet_scenes.GROUPS``).

For every instance and planner:

* **solved**: a plan (or for ORCA, every robot at its goal within the time limit) with no
  contact: in the plan check (exact, between samples: centres >= 2 radii + clearance) and when
  every reference is driven by the shipped MERNN controller in the kinematic model (Eqs. 1-3,
  same as the simulator; the reference's turns in place tracked as the controller node tracks them, since
  2026-12-17: before, the headings were left out and a turn on the spot was driven as a tight arc): centres >= 2 radii. ORCA is checked on its own driven trajectories.
* **makespan / solo** = last arrival over the longest solo duration, **SoC / solo** = sum of
  arrival times over the sum of solo durations; a robot's solo duration is the duration of its
  own QOPSO reference planned alone (its shortest collision-free path at the nominal speed).
* **min sep**: smallest centre distance [m] over the driven trajectories of the solved instances (a failed
  one's contact is in its line of the listing; "-" when none is solved).
* **time**: planning wall time [s] (ORCA: the compute time of its whole run).

``--more-rooms`` runs, instead of the families, 12 more random rooms (8 of 25 robots, 4 of 50;
``fleet_scenes.MORE_ROOMS``): how the planners do beyond the table's few rooms per size.
``--swaps`` runs, instead, fleets whose goals are other robots' starts and share their way out
(``fleet_scenes.swaps``: 1, 3 and 5 pairs swapping through one doorway, mirrored grids, T-junctions of corridors
one robot wide): not well formed, so the space-time planner may need its two phases (``fleet/step_aside.py``) or
to move one robot at a time (``one_at_a_time.py``).
``--scale`` adds the 100 m x 100 m map with 10 robots: planning time and peak memory (RSS of a
child process that only plans). Figures are measured on this machine as it is (shared): the load
average is printed with them.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import fleet_scenes  # noqa: E402
from orca import run_orca  # noqa: E402

from mrnav_controller.control.controllers import make_controller  # noqa: E402
from mrnav_controller.evaluation.tracking import simulate  # noqa: E402
from mrnav_planner.config import PlannerConfig  # noqa: E402
from mrnav_planner.fleet.coordination import first_conflict  # noqa: E402
from mrnav_planner.planner import PlanningError, plan  # noqa: E402
from mrnav_sim.model.scenario import parse_scenario  # noqa: E402

PLANNERS = ("space-time", "start-delays", "ORCA")


def motions_of(p, dt: float) -> list:
    """Every robot's reference positions every T from t = 0 (waiting at its start before it begins)."""
    return [xy for xy, _yaw in poses_of(p, dt)]


def poses_of(p, dt: float) -> list:
    """Every robot's reference (positions (K, 2) [m], headings (K,) [rad]) every T from t = 0, held at its start
    before it begins: the headings carry its turns in place, which the controller tracks as the node does."""
    out = []
    for r in p.robots:
        k0 = int(round(r.reference.t[0] / dt))
        out.append((np.vstack([np.repeat(r.reference.xy[:1], k0, axis=0), r.reference.xy]),
                    np.concatenate([np.repeat(r.reference.yaw[:1], k0), r.reference.yaw])))
    return out


def min_separation(tracks: list) -> float:
    """Smallest centre distance [m] of robots sampled together (each parked at its last sample)."""
    h = max(len(t) for t in tracks)
    pos = np.stack([t[np.minimum(np.arange(h), len(t) - 1)] for t in tracks], axis=1)  # (h, n, 2)
    best = math.inf
    for i in range(pos.shape[1]):
        d = np.hypot(*(pos[:, i + 1:] - pos[:, i:i + 1]).transpose(2, 0, 1))
        if d.size:
            best = min(best, float(d.min()))
    return best


def solo_durations(scn, doc: dict) -> list:
    """Duration [s] of each robot's reference planned alone."""
    out = []
    for r in doc["robots"]:
        single = parse_scenario({**doc, "robots": [r]})
        out.append(float(plan(single).robots[0].reference.t[-1]))
    return out


def run_planner(scn, mode: str, controller) -> dict:
    t0 = time.perf_counter()
    try:
        p = plan(scn, config=PlannerConfig(coordination=mode))
    except PlanningError as exc:
        return {"solved": False, "time": time.perf_counter() - t0, "why": str(exc)[:90]}
    seconds = time.perf_counter() - t0
    dt = scn.sample_time
    poses = poses_of(p, dt)
    refs = [xy for xy, _yaw in poses]
    need = 2 * scn.robot.radius + scn.clearance
    plan_ok = all(first_conflict(refs[i], refs[i + 1:], need - 1e-9) is None for i in range(len(refs)))
    driven = [simulate(xy, dt, scn.robot, controller, turn_yaw=yaw).poses[:, :2] for xy, yaw in poses]
    sep = min_separation(driven) if len(driven) > 1 else math.inf
    arrivals = [float(r.reference.t[-1]) for r in p.robots]
    ok = plan_ok and sep >= 2 * scn.robot.radius
    why = "" if ok else ("plan check: robots closer than 2 radii + clearance" if not plan_ok else
                         f"driven: contact (centres {sep:.3f} m apart)")
    return {"solved": ok, "time": seconds, "arrivals": arrivals, "sep": sep, "plan_ok": plan_ok, "why": why}


def run_orca_case(scn, doc: dict, solo: list) -> dict:
    waypoints = []
    for r in doc["robots"]:
        waypoints.append(plan(parse_scenario({**doc, "robots": [r]})).robots[0].waypoints)
    res = run_orca(scn, waypoints, time_limit=2.0 * max(solo) + 60.0)
    sep = min_separation([res.xy[:, i] for i in range(res.xy.shape[1])]) if len(solo) > 1 else math.inf
    missing = sum(a is None for a in res.arrival)
    ok = not missing and sep >= 2 * scn.robot.radius
    why = "" if ok else (f"{missing} robot(s) not at the goal after {2.0 * max(solo) + 60.0:.0f} s" if missing else
                         f"contact (centres {sep:.3f} m apart)")
    return {"solved": ok, "time": res.seconds, "arrivals": res.arrival if ok else None, "sep": sep, "why": why}


def _fmt(values, worst=max):
    if not values:
        return "-"
    return f"{statistics.median(values):.2f} / {worst(values):.2f}"


def _row(family: str, name: str, rs: list) -> str:
    """One table row: planner ``name``'s results ``rs`` on the instances of ``family``."""
    ok = [r for r in rs if r["solved"]]
    seps = [r["sep"] for r in ok if "sep" in r and math.isfinite(r["sep"])]
    if not ok:
        return f"| {family} | {name} | {len(ok)}/{len(rs)} | - | - | - | {_fmt([r['time'] for r in rs])} |"
    return (f"| {family} | {name} | {len(ok)}/{len(rs)} | {_fmt([r['ms'] for r in ok])} | "
            f"{_fmt([r['soc'] for r in ok])} | {f'{min(seps):.3f}' if seps else '-'} | "
            f"{_fmt([r['time'] for r in rs])} |")


def scale_case() -> str:
    """Plan the 100 m x 100 m map with 10 robots in a child process; its wall time and peak RSS."""
    code = ("import time,resource;from mrnav_planner.randmaps import random_scenario;"
            "from mrnav_planner.planner import plan;s=random_scenario(5,100.0,10,40);t=time.perf_counter();"
            "p=plan(s,progress=lambda x:print('  ..',x,flush=True));"
            "print('SCALE',time.perf_counter()-t,resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024,"
            "max(r.reference.t[-1] for r in p.robots))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    line = [x for x in out.stdout.splitlines() if x.startswith("SCALE")]
    if not line:
        return f"100 m map: failed: {out.stderr.strip()[-300:]}"
    _, secs, rss, makespan = line[0].split()
    return (f"100 m x 100 m map, 10 robots, 40 obstacles: planned in {float(secs):.1f} s wall, peak RSS "
            f"{float(rss):.0f} MB (makespan {float(makespan):.0f} s)")


def _matches(wanted: str, name: str, exact: bool) -> bool:
    return wanted == name if exact else wanted in name


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME",
                    help="instance names containing one of these (e.g. corridor, bay, room-25, circle-swap-8; "
                         "an unknown one lists the names)")
    ap.add_argument("--exact", action="store_true",
                    help="--only names whole instance names (circle-swap-4 without circle-swap-4-pillar)")
    ap.add_argument("--no-orca", action="store_true", help="leave the ORCA baseline out (it drives every instance)")
    ap.add_argument("--delays-up-to", type=int, default=30, metavar="N",
                    help="run the former start-delay planner only on instances of at most N robots "
                         "(it takes minutes on the 50-robot rooms; default 30)")
    ap.add_argument("--scale", action="store_true", help="also the 100 m map with 10 robots")
    ap.add_argument("--more-rooms", action="store_true",
                    help="instead of the families, more random rooms (fleet_scenes.MORE_ROOMS: 8 of 25 robots, 4 of 50)")
    ap.add_argument("--swaps", action="store_true",
                    help="instead of the families, fleets whose goals are other robots' starts (fleet_scenes.swaps: "
                         "swaps through a doorway, mirrored grids, T-junctions)")
    args = ap.parse_args(argv)
    if args.delays_up_to < 0:
        ap.error(f"--delays-up-to must be a robot count >= 0 (0: never), got {args.delays_up_to}")
    if args.more_rooms and args.swaps:
        ap.error("give --more-rooms or --swaps, not both")
    cases = fleet_scenes.more_rooms() if args.more_rooms else fleet_scenes.swaps() if args.swaps else \
        fleet_scenes.families()
    if args.only is not None:
        names = [doc["name"] for _family, doc in cases]
        unknown = [o for o in args.only if not any(_matches(o, n, args.exact) for n in names)]
        if unknown:
            ap.error(f"--only {' '.join(unknown)}: no instance name {'is' if args.exact else 'contains'} "
                     f"{'it' if len(unknown) == 1 else 'them'}; the names: {', '.join(names)}")
    from mrnav_sim.model.kinematics import RobotParams

    controller = make_controller("mernn", RobotParams(), sample_time=0.1)
    rows: dict = {}
    sizes: list = []  # robots per instance planned
    t_all = time.perf_counter()
    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared)", flush=True)
    for family, doc in cases:
        if args.only and not any(_matches(o, doc["name"], args.exact) for o in args.only):
            continue
        scn = parse_scenario(doc)
        try:
            solo = solo_durations(scn, doc)
        except PlanningError as exc:  # not solvable: a robot has no path even alone
            print(f"{doc['name']:24s} n={len(doc['robots']):2d} | skipped, not solvable: {exc}", flush=True)
            continue
        results = {"space-time": run_planner(scn, "space_time", controller)}
        sizes.append(len(solo))
        if len(solo) <= args.delays_up_to:
            results["start-delays"] = run_planner(scn, "start_delays", controller)
        if not args.no_orca:
            results["ORCA"] = run_orca_case(scn, doc, solo)
        line = [f"{doc['name']:24s} n={len(solo):2d}"]
        for name, r in results.items():
            if r["solved"]:
                arr = r["arrivals"]
                r["ms"] = max(arr) / max(solo)
                r["soc"] = sum(arr) / sum(solo)
                line.append(f"{name}: ms {r['ms']:.2f} soc {r['soc']:.2f} sep {r['sep']:.3f} {r['time']:.1f}s")
            else:
                line.append(f"{name}: FAILED {r.get('why', '')} ({r['time']:.1f}s)")
            rows.setdefault(family, {}).setdefault(name, []).append(r)
        print(" | ".join(line), flush=True)
    print(f"\nload average at end: {os.getloadavg()[0]:.1f}; benchmark took {time.perf_counter() - t_all:.0f} s\n")
    print("| family | planner | solved | makespan / solo (median / worst) | SoC / solo (median / worst) "
          "| min sep [m] | time [s] (median / worst) |")
    print("|---|---|---|---|---|---|---|")
    for family, by in rows.items():
        for name in PLANNERS:
            if by.get(name):
                print(_row(family, name, by[name]))
    for group, members in fleet_scenes.GROUPS.items():  # the families that the table shows per size
        if sum(1 for f in members if f in rows) < 2:
            continue
        for name in PLANNERS:
            rs = [r for f in members for r in rows.get(f, {}).get(name, [])]
            if rs:
                print(_row(f"**{group}**", name, rs))
    if any(n > args.delays_up_to for n in sizes):
        print(f"\nstart-delays: run on the instances of at most {args.delays_up_to} robots (--delays-up-to), so its "
              f"'solved' counts fewer instances ({sum(1 for n in sizes if n > args.delays_up_to)} left out)")
    if args.scale:
        print("\n" + scale_case())
    return 0


if __name__ == "__main__":
    sys.exit(main())
