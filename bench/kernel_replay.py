"""The coordination kernel of this tree against an earlier revision's, call by call, on the same inputs.

Run: ``.venv/bin/python bench/kernel_replay.py [--against REV] [--rooms 25:1 25:3 50:1 ...]``

For each room (a seeded 10 m x 10 m room of ``bench/fleet_scenes.py``) the earlier revision plans
the fleet in a child process, recording every call of the coordination kernel: each velocity tuning
(``tune``: the path's stations, the other robots' trajectories, distance, horizon, options) and
each exact separation check (``first_conflict``), with their answers. Both revisions then replay
the very same calls, each in its own child process, and the answers of this tree are compared with
the recorded ones: every Tuned (its samples, stations, arrival, waits) or Blocked (place, blocker,
sample) and every first conflict must be identical (exit 1 when any differs); of a tuning that may
give up (``give_up``, whose caller wants only a timing) a Blocked is compared only as Blocked (where
it gave up depends on how tight the bound is). Printed per room: the
calls, how many differ, and the CPU seconds [s] each revision spends in them (process time, the
indexing of the other robots and the station profiles built outside the timed part, as the planner
builds them once for many calls). The machine is shared, so the ratio of one run is the telling figure.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from fleet_speed import PACKAGES, ROOT, export  # noqa: E402

RECORD = """
import pickle, sys
sys.path.insert(0, {bench!r})
import fleet_scenes
from mrnav_sim.model.scenario import parse_scenario
from mrnav_planner import planner
from mrnav_planner.fleet import coordination as co, velocity_tuning as vt
from mrnav_planner.fleet.traffic import Traffic

calls = []
tune, first_conflict, init = co.tune, co.first_conflict, vt.Stations.__init__

def stations_init(self, *args, **kwargs):  # (since 8d4e6ff also a speed cap: cap, cap_length)
    self._args = (args, kwargs)
    init(self, *args, **kwargs)

def answer(r):
    if isinstance(r, vt.Tuned):
        return ("Tuned", r.xy, r.yaw, r.arrival, r.waited)
    return ("Blocked", tuple(float(v) for v in r.station_xy), r.blocker, r.sample)

def recorded_tune(st, others, distance, max_samples, prefix=True, give_up=False):
    r = tune(st, others, distance, max_samples, prefix=prefix, give_up=give_up)
    trajs = list(others.trajectories if isinstance(others, Traffic) else others)
    calls.append(("tune", st._args, trajs, distance, max_samples, prefix, give_up, answer(r)))
    return r

def recorded_first_conflict(xy, others, distance):
    r = first_conflict(xy, others, distance)
    calls.append(("first_conflict", xy, list(others), distance, r))
    return r

vt.Stations.__init__ = stations_init
co.tune, co.first_conflict = recorded_tune, recorded_first_conflict
n, s = {n}, {seed}
planner.plan(parse_scenario(fleet_scenes.room(n, 5 + (s * 5) % 11, s)))
with open({out!r}, "wb") as fh:
    pickle.dump(calls, fh)
"""

REPLAY = """
import pickle, time
import numpy as np
from mrnav_planner.fleet import coordination as co, velocity_tuning as vt
from mrnav_planner.fleet.traffic import Traffic

def answer(r):
    if isinstance(r, vt.Tuned):
        return ("Tuned", r.xy, r.yaw, r.arrival, r.waited)
    return ("Blocked", tuple(float(v) for v in r.station_xy), r.blocker, r.sample)

def same(a, b):
    return len(a) == len(b) and all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
                                    for x, y in zip(a, b))

with open({path!r}, "rb") as fh:
    calls = pickle.load(fh)
secs = {{"tune": 0.0, "first_conflict": 0.0}}
differ = 0
for c in calls:
    if c[0] == "tune":
        _, args, trajs, distance, max_samples, prefix, give_up, want = c
        st, others = vt.Stations(*args[0], **args[1]), Traffic(trajs)
        t = time.process_time()
        got = answer(vt.tune(st, others, distance, max_samples, prefix=prefix, give_up=give_up))
        secs["tune"] += time.process_time() - t
        if give_up and got[0] == want[0] == "Blocked":  # where it gave up: not used, and earlier with a tighter bound
            got, want = got[:1], want[:1]
        differ += not same(got, want)
    else:
        _, xy, others, distance, want = c
        t = time.process_time()
        got = co.first_conflict(xy, others, distance)
        secs["first_conflict"] += time.process_time() - t
        differ += got != want
print("RESULT", len(calls), differ, secs["tune"], secs["first_conflict"])
"""


def _child(src_root: Path, code: str) -> str:
    path = os.pathsep.join(str(src_root / "src" / p) for p in PACKAGES)
    env = {**os.environ, "PYTHONPATH": path + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    if out.returncode:
        raise RuntimeError(out.stderr.strip()[-400:])
    return out.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", default="main", help="git revision that records the calls (default main)")
    ap.add_argument("--rooms", nargs="*", default=["25:1", "25:3", "50:1"], metavar="N:SEED",
                    help="rooms of bench/fleet_scenes.py: N robots, seed SEED (default 25:1 25:3 50:1)")
    args = ap.parse_args(argv)
    rooms = []
    for r in args.rooms:
        try:
            n, seed = (int(v) for v in r.split(":"))
            if n < 1:
                raise ValueError(r)
            rooms.append((n, seed))
        except ValueError:
            print(f"error: --rooms wants N:SEED, got {r!r}", file=sys.stderr)
            return 2
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        try:
            old_root = export(args.against, Path(tmp))
        except subprocess.CalledProcessError:
            print(f"error: cannot export revision {args.against!r}", file=sys.stderr)
            return 2
        print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared)", flush=True)
        print(f"| room | kernel calls | answers that differ | {args.against}: tune, first_conflict [s CPU] | "
              "this tree: tune, first_conflict [s CPU] | ratio |")
        print("|---|---|---|---|---|---|")
        for n, s in rooms:
            rec = str(Path(tmp) / f"calls_{n}_{s}.pkl")
            _child(old_root, RECORD.format(bench=str(HERE), n=n, seed=s, out=rec))
            figures = {}
            for name, root in (("old", old_root), ("new", ROOT)):
                line = [x for x in _child(root, REPLAY.format(path=rec)).splitlines() if x.startswith("RESULT")][0]
                calls, differ, tune_s, fc_s = line.split()[1:]
                figures[name] = (int(calls), int(differ), float(tune_s), float(fc_s))
            calls, differ, t_new, f_new = figures["new"]
            _, _, t_old, f_old = figures["old"]
            bad += differ
            print(f"| {n} robots, seed {s} | {calls} | {differ} | {t_old:.2f}, {f_old:.2f} | {t_new:.2f}, {f_new:.2f} | "
                  f"{(t_old + f_old) / max(t_new + f_new, 1e-9):.2f} |", flush=True)
        print(f"load average now: {os.getloadavg()[0]:.1f}", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
