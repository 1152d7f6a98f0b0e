"""Fleet planning time, this tree against an earlier revision, side by side on the same rooms in one run.

Run: ``.venv/bin/python bench/fleet_speed.py [--against REV] [--rooms 25:1 50:1 ...] [--repeat N] [--set KEY=VALUE ...]``

The earlier revision's ``src/`` is exported with ``git archive`` into a temporary folder; every
instance (a seeded 10 m x 10 m room of ``bench/fleet_scenes.py``) is planned by both in child
processes, old and new one after the other (alternating which goes first), so both meet the same
machine load. Printed per instance and code: planning wall time [s], makespan and sum of arrival
times [s] (the same plan gives the same figures), and the load average. The machine is shared, so
the ratio old / new of one run is the telling figure, not the seconds alone. ``--set`` changes a
planner parameter of this tree only (e.g. ``--set order_rounds=0``: the new code without the extra
priority orders), printed with its rows.
"""
from __future__ import annotations

import argparse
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
from mrnav_planner.config import PlannerConfig
from mrnav_planner.planner import plan
n, s = {n}, {seed}
scn = parse_scenario(fleet_scenes.room(n, 5 + (s * 5) % 11, s))
t = time.perf_counter()
p = plan(scn, config=PlannerConfig(**{overrides!r}))
print("RESULT", time.perf_counter() - t, len(p.robots), max(r.reference.t[-1] for r in p.robots),
      sum(r.reference.t[-1] for r in p.robots))
"""


def export(rev: str, into: Path) -> Path:
    """The ``src/<package>/`` folders of ``rev`` under ``into``; returns the folder to put first on sys.path."""
    tar = into / "src.tar"
    with open(tar, "wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=fh, check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(into, filter="data")
    return into


def run_one(src_root: Path, n: int, seed: int, overrides: Optional[dict] = None) -> tuple:
    """(seconds, robots, makespan [s], sum of arrivals [s]) of planning one room with the code under
    ``src_root`` (planner parameters ``overrides`` {name: value} set)."""
    path = os.pathsep.join(str(src_root / "src" / p) for p in PACKAGES)
    env = {**os.environ, "PYTHONPATH": path + os.pathsep + os.environ.get("PYTHONPATH", "")}
    child = CHILD.format(bench=str(HERE), n=n, seed=seed, overrides=dict(overrides or {}))
    out = subprocess.run([sys.executable, "-c", child],
                         capture_output=True, text=True, env=env)
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT")]
    if not line:
        raise RuntimeError(f"room {n}:{seed} failed: {out.stderr.strip()[-300:]}")
    secs, robots, makespan, soc = line[0].split()[1:]
    return float(secs), int(robots), float(makespan), float(soc)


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
    ap.add_argument("--rooms", nargs="*", default=["25:1", "25:3", "50:1"], metavar="N:SEED")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each instance and code (median kept)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="planner parameters of this tree only (int, float or text values)")
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq or not key:
            print(f"error: --set wants KEY=VALUE, got {item!r}", file=sys.stderr)
            return 2
        overrides[key] = _value(value)
    rooms = []
    for r in args.rooms:
        try:
            n, s = (int(v) for v in r.split(":"))
        except ValueError:
            print(f"error: --rooms wants N:SEED, got {r!r}", file=sys.stderr)
            return 2
        rooms.append((n, s))
    with tempfile.TemporaryDirectory() as tmp:
        try:
            old_root = export(args.against, Path(tmp))
        except subprocess.CalledProcessError:
            print(f"error: cannot export revision {args.against!r}", file=sys.stderr)
            return 2
        print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared)", flush=True)
        print("| room (robots placed) | code | time [s] (median) | makespan [s] | sum of arrivals [s] |")
        print("|---|---|---|---|---|")
        for n, s in rooms:
            times = {"old": [], "new": []}
            last = {}
            for k in range(args.repeat):
                pair = [("old", old_root), ("new", ROOT)]
                for name, root in (pair if k % 2 == 0 else pair[::-1]):
                    secs, robots, makespan, soc = run_one(root, n, s, overrides if name == "new" else None)
                    times[name].append(secs)
                    last[name] = (robots, makespan, soc)
            for name in ("old", "new"):
                robots, makespan, soc = last[name]
                label = args.against if name == "old" else "this tree" + "".join(f", {a}" for a in args.set)
                print(f"| {n} robots, seed {s} ({robots}) | {label} | {statistics.median(times[name]):.2f} | "
                      f"{makespan:.1f} | {soc:.1f} |", flush=True)
            print(f"load average now: {os.getloadavg()[0]:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
