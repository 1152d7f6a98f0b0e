"""Fleet planning time, this tree against an earlier revision, side by side on the same rooms in one run.

Run: ``.venv/bin/python bench/fleet_speed.py [--against REV] [--rooms 25:1 50:1 ...] [--repeat N] [--set KEY=VALUE ...]``

The earlier revision's ``src/`` is exported with ``git archive`` into a temporary folder; every
instance (a seeded 10 m x 10 m room of ``bench/fleet_scenes.py``) is planned by both in child
processes, old and new one after the other (alternating which goes first), so both meet the same
machine load; ``--solo-workers N`` adds this tree with N solo-path worker processes as a third code.
Printed per instance and code: planning wall time [s], its CPU time [s] (the child's own: less
sensitive to the other sessions' load than the wall time; workers not counted), the part of it spent
on the robots' solo paths (the stage ``path.solo.solo_paths``, wall time in the child, its workers included), the solo paths
planned again in the same child (warm, the faster of two runs, per robot [ms]), makespan and sum of arrival times [s] (the same
plan gives the same figures) and both as ratios to the solo bound (the largest and the sum of the robots' solo
durations, each robot planned alone, as in ``bench/fleet.py``: the issue's quality goals), and the load average. The machine is shared, so the ratio old / new of
one run is the telling figure, not the seconds alone. ``--set`` changes a planner parameter of this
tree only (e.g. ``--set order_rounds=0``: the new code without the extra priority orders), printed
with its rows; with ``--set-both`` of the earlier revision too (e.g. ``--set neighbourhood_rounds=0
--set-both``: both codes' base pass alone). The children's CPU [s] is that of the processes the plan
forked and reaped (speculative searches, helpers building paths ahead).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Optional

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PACKAGES = ("mrnav_planner", "mrnav_sim", "mrnav_controller")

CHILD = """
import sys, time
sys.path.insert(0, {bench!r})
import fleet_scenes
from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner.planner import plan
try:  # where the solo stage lives (since the planner was cut into modules), else in the planner (earlier revisions)
    from mrnav_planner.path import solo as stages
    names = ("plan_single", "solo_paths")
except ImportError:
    from mrnav_planner import planner as stages
    names = ("_plan_single", "_solo_paths")
solo = [0.0]
single = getattr(stages, names[0])  # each robot's path alone (timed again below, warm, in this process)
stage = getattr(stages, names[1])  # the solo stage: every robot's path alone (in worker processes or this one)

def timed_stage(*args, **kwargs):
    t0 = time.perf_counter()
    try:
        return stage(*args, **kwargs)
    finally:
        solo[0] += time.perf_counter() - t0

setattr(stages, names[1], timed_stage)
n, s = {n}, {seed}
scn = parse_scenario(fleet_scenes.room(n, 5 + (s * 5) % 11, s))
from mrnav_planner.config import PlannerConfig
t, c = time.perf_counter(), time.process_time()
p = plan(scn, config=PlannerConfig(**{overrides!r}))
print("CPU", time.process_time() - c)
import os
kids = os.times()
print("KIDS", kids.children_user + kids.children_system)
print("RESULT", time.perf_counter() - t, len(p.robots), max(r.reference.t[-1] for r in p.robots),
      sum(r.reference.t[-1] for r in p.robots), solo[0])
# the solo stage alone again, twice, in this warmed-up process (no first-call costs): the faster run
import numpy as np
from mrnav_planner.path.clearance import SafeModel
cfg = PlannerConfig()
warm = float("inf")
for _ in range(2):
    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, scn.safety_radius + cfg.margin, cfg.polygon_sides)
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    for task in scn.robots:
        single(scn, cfg, task, model, scn.obstacles, np.random.default_rng(rng.integers(2 ** 63)))
    warm = min(warm, time.perf_counter() - t)
print("WARM", warm / len(scn.robots))
"""


def export(rev: str, into: Path) -> Path:
    """The ``src/<package>/`` folders of ``rev`` under ``into``; returns the folder to put first on sys.path."""
    tar = into / "src.tar"
    with open(tar, "wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=fh, check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(into, filter="data")
    return into


def parse_rooms(texts) -> Optional[list]:
    """[(robots, seed)] from ``N:SEED`` texts, or None after printing what is wrong."""
    rooms = []
    for r in texts:
        try:
            n, s = (int(v) for v in r.split(":"))
        except ValueError:
            print(f"error: --rooms wants N:SEED, got {r!r}", file=sys.stderr)
            return None
        rooms.append((n, s))
    return rooms


def export_or_say(rev: str, into: Path) -> Optional[Path]:
    """:func:`export`, or None after printing that ``rev`` cannot be exported; prints the load average."""
    try:
        root = export(rev, into)
    except subprocess.CalledProcessError:
        print(f"error: cannot export revision {rev!r}", file=sys.stderr)
        return None
    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared)", flush=True)
    return root


def run_one(src_root: Path, n: int, seed: int, workers: int = 0, overrides: Optional[dict] = None) -> tuple:
    """(seconds, robots, makespan [s], sum of arrivals [s], seconds of the solo paths, warm solo seconds per
    robot, CPU seconds of the plan: this process's, workers not counted, CPU seconds of the processes it forked
and reaped) of planning one room with the code
    under ``src_root`` (planner parameters ``overrides`` {name: value} set; with ``workers`` > 0 also that many solo-path worker processes, ``solo_workers``: their solo
    seconds in the plan are not measured, -1)."""
    path = os.pathsep.join(str(src_root / "src" / p) for p in PACKAGES)
    env = {**os.environ, "PYTHONPATH": path + os.pathsep + os.environ.get("PYTHONPATH", "")}
    overrides = dict(overrides or {}, **({"solo_workers": workers} if workers else {}))
    child = CHILD.format(bench=str(HERE), n=n, seed=seed, workers=workers, overrides=overrides)
    out = subprocess.run([sys.executable, "-c", child],
                         capture_output=True, text=True, env=env)
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT")]
    if not line:
        raise RuntimeError(f"room {n}:{seed} failed: {out.stderr.strip()[-300:]}")
    secs, robots, makespan, soc, solo = line[0].split()[1:]
    warm = [float(x.split()[1]) for x in out.stdout.splitlines() if x.startswith("WARM")]
    cpu = [float(x.split()[1]) for x in out.stdout.splitlines() if x.startswith("CPU")]
    kids = [float(x.split()[1]) for x in out.stdout.splitlines() if x.startswith("KIDS")]
    return (float(secs), int(robots), float(makespan), float(soc), float(solo), warm[0] if warm else -1.0,
            cpu[0] if cpu else -1.0, kids[0] if kids else -1.0)


def solo_bound(n: int, seed: int) -> tuple:
    """(largest, sum) [s] of the solo durations of the room's robots (each planned alone, this tree: the bound the
    issue's ratios are taken to, as in ``bench/fleet.py``); (nan, nan) where a robot has no solo path."""
    import fleet
    import fleet_scenes
    from mrnav_planner.errors import PlanningError
    from mrnav_sim.model.scenario import parse_scenario

    doc = fleet_scenes.room(n, 5 + (seed * 5) % 11, seed)
    try:
        solo = fleet.solo_durations(parse_scenario(doc), doc)
    except PlanningError:
        return math.nan, math.nan
    return max(solo), sum(solo)


def ratio(value: float, bound: float) -> str:
    """``value`` / ``bound`` to 3 decimals, "-" without a bound."""
    return "-" if not bound > 0 else f"{value / bound:.3f}"


def _value(text: str):
    """``text`` as an int, else a float, else itself."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", default="main", help="git revision to compare with (default main)")
    ap.add_argument("--rooms", nargs="*", default=["25:1", "25:3", "50:1"], metavar="N:SEED",
                    help="random rooms of bench/fleet_scenes.py as robots:seed (default 25:1 25:3 50:1)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each instance and code (median kept)")
    ap.add_argument("--solo-workers", type=int, default=0, metavar="N",
                    help="also run this tree with N solo-path worker processes (solo_workers = N), as a third code "
                         "(default 0: no third code)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="planner parameters of this tree only (int, float or text values)")
    ap.add_argument("--set-both", action="store_true", help="--set the earlier revision's parameters too")
    args = ap.parse_args(argv)
    from bench_args import at_least, refused

    if refused([at_least("--repeat", args.repeat, 1), at_least("--solo-workers", args.solo_workers, 0)]):
        return 2
    overrides = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq or not key:
            print(f"error: --set wants KEY=VALUE, got {item!r}", file=sys.stderr)
            return 2
        overrides[key] = _value(value)
    from mrnav_planner.config import PlannerConfig

    known = {f.name for f in dataclasses.fields(PlannerConfig)}
    if refused([f"--set: no planner parameter {k!r} (this tree's: {', '.join(sorted(known))})"
                for k in overrides if k not in known]):
        return 2
    rooms = parse_rooms(args.rooms)
    if rooms is None:
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        old_root = export_or_say(args.against, Path(tmp))
        if old_root is None:
            return 2
        print("| room (robots placed) | code | time [s] (median) | CPU [s] (median) | children's CPU [s] (median) | "
              "of it solo paths [s] | solo, warm [ms/robot] | makespan [s] | sum of arrivals [s] | makespan / solo "
              "| SoC / solo |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for n, s in rooms:
            bound = solo_bound(n, s)
            codes = [("old", old_root, 0), ("new", ROOT, 0)]
            if args.solo_workers > 0:
                codes.append(("workers", ROOT, args.solo_workers))
            times = {name: [] for name, _, _ in codes}
            workers_of = {name: w for name, _, w in codes}
            solos = {name: [] for name, _, _ in codes}
            cpus = {name: [] for name, _, _ in codes}
            warms = {name: [] for name, _, _ in codes}
            kids = {name: [] for name, _, _ in codes}
            last = {}
            for k in range(args.repeat):
                for name, root, workers in (codes if k % 2 == 0 else codes[::-1]):
                    secs, robots, makespan, soc, solo, warm, cpu, kid = run_one(
                        root, n, s, workers, overrides if name != "old" or args.set_both else None)
                    kids[name].append(kid)
                    times[name].append(secs)
                    cpus[name].append(cpu)
                    solos[name].append(solo)
                    warms[name].append(warm)
                    last[name] = (robots, makespan, soc)
            for name, _, _ in codes:
                robots, makespan, soc = last[name]
                solo = statistics.median(solos[name])
                solo_text = "-" if solo < 0 else f"{solo:.2f}"
                warm_text = "-" if workers_of[name] else f"{1000 * statistics.median(warms[name]):.1f}"
                label = {"old": args.against, "new": "this tree",
                         "workers": f"this tree, {args.solo_workers} solo workers"}[name]
                label += "".join(f", {a}" for a in args.set) if name != "old" or args.set_both else ""
                print(f"| {n} robots, seed {s} ({robots}) | {label} | {statistics.median(times[name]):.2f} | "
                      f"{statistics.median(cpus[name]):.2f} | {statistics.median(kids[name]):.2f} | "
                      f"{solo_text} | {warm_text} | {makespan:.1f} | {soc:.1f} | {ratio(makespan, bound[0])} | "
                      f"{ratio(soc, bound[1])} |", flush=True)
            print(f"load average now: {os.getloadavg()[0]:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
