"""Do two revisions plan the same fleets? Every robot's reference compared sample by sample.

Run: ``.venv/bin/python bench/fleet_same_plans.py [--against REV] [--rooms 10:1 25:3 ...] [--quick]``

For speed-ups that must not change answers: the fleet examples of ``config/`` and seeded instances
of ``bench/fleet_scenes.py`` (a circle swap around a pillar, a corridor with a bay, a junction,
rooms of 10, 25 and 50 robots) are planned by the earlier revision (its ``src/`` exported with
``git archive``, as in ``bench/fleet_speed.py``) and by this tree, each in a child process; every
robot's ``t``, ``x``, ``y`` and ``yaw`` must be equal, sample for sample (``numpy.array_equal``),
and so must the plan's notes. Prints one line per scenario (same / differs, with the first robot
and sample that differ, and both planning times) and exits 1 when any differs (2: bad arguments).
"""
from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from fleet_speed import PACKAGES, ROOT, HERE, export_or_say, parse_rooms

CHILD = """
import pickle, sys, time
sys.path.insert(0, {bench!r})
import fleet_scenes
from mrnav_sim.model.scenario import load_scenario, parse_scenario
from mrnav_planner.planner import plan
spec = {spec!r}
scn = load_scenario(spec[1]) if spec[0] == "file" else parse_scenario(getattr(fleet_scenes, spec[0])(*spec[1]))
t = time.perf_counter()
p = plan(scn)
secs = time.perf_counter() - t
refs = {{r.name: (r.reference.t, r.reference.x, r.reference.y, r.reference.yaw) for r in p.robots}}
with open({out!r}, "wb") as fh:
    pickle.dump((secs, refs, tuple(p.notes), {{r.name: tuple(r.notes) for r in p.robots}}), fh)
"""

EXAMPLES = ("swap_two_robots.yaml", "corridor_passing_bay.yaml", "circle_swap_eight.yaml", "dense_room.yaml")


def plan_with(src_root: Path, spec: tuple, out: Path) -> tuple:
    """(seconds, {robot: (t, x, y, yaw)}, plan notes, {robot: notes}) of planning ``spec`` with the code under
    ``src_root``: spec is ("file", path) or (fleet_scenes function name, arguments)."""
    path = os.pathsep.join(str(src_root / "src" / p) for p in PACKAGES)
    env = {**os.environ, "PYTHONPATH": path + os.pathsep + os.environ.get("PYTHONPATH", "")}
    res = subprocess.run([sys.executable, "-c", CHILD.format(bench=str(HERE), spec=spec, out=str(out))],
                         capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise RuntimeError(f"{spec} failed: {res.stderr.strip()[-400:]}")
    with open(out, "rb") as fh:
        return pickle.load(fh)


def first_difference(old: tuple, new: tuple) -> str:
    """'' when both plans are the same, else where they first differ (robot, field, sample)."""
    _, a, a_notes, a_robot_notes = old
    _, b, b_notes, b_robot_notes = new
    if sorted(a) != sorted(b):
        return f"robots {sorted(a)} against {sorted(b)}"
    for name in a:
        for field, u, v in zip(("t", "x", "y", "yaw"), a[name], b[name]):
            if len(u) != len(v):
                return f"{name}: {len(u)} against {len(v)} samples"
            if not np.array_equal(u, v):
                k = int(np.flatnonzero(u != v)[0])
                return f"{name}: {field} at sample {k} ({u[k]!r} against {v[k]!r})"
        if a_robot_notes[name] != b_robot_notes[name]:
            return f"{name}: notes {a_robot_notes[name]} against {b_robot_notes[name]}"
    if a_notes != b_notes:
        return f"plan notes {a_notes} against {b_notes}"
    return ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", default="main", help="git revision to compare with (default main)")
    ap.add_argument("--rooms", nargs="*", default=["10:1", "10:3", "25:1", "25:3", "50:1"], metavar="N:SEED",
                    help="random rooms of bench/fleet_scenes.py as robots:seed (default 10:1 10:3 25:1 25:3 50:1)")
    ap.add_argument("--quick", action="store_true", help="no 50-robot room")
    args = ap.parse_args(argv)
    specs = [(f"config/{e}", ("file", str(ROOT / "config" / e))) for e in EXAMPLES]
    specs += [("circle swap of 16 around a pillar", ("circle_swap", (16, True))),
              ("corridor 0.8 m with a bay", ("corridor", (0.8, True))),
              ("junction, 2 per arm", ("junction", (2,)))]
    rooms = parse_rooms(args.rooms)
    if rooms is None:
        return 2
    specs += [(f"room {n} robots, seed {s}", ("room", (n, 5 + (s * 5) % 11, s)))
              for n, s in rooms if not (args.quick and n >= 50)]
    differ = 0
    with tempfile.TemporaryDirectory() as tmp:
        old_root = export_or_say(args.against, Path(tmp))
        if old_root is None:
            return 2
        for label, spec in specs:
            old = plan_with(old_root, spec, Path(tmp) / "old.pkl")
            new = plan_with(ROOT, spec, Path(tmp) / "new.pkl")
            diff = first_difference(old, new)
            differ += bool(diff)
            samples = sum(len(v[0]) for v in new[1].values())
            print(f"{label}: {'DIFFERS, ' + diff if diff else 'same'} ({len(new[1])} robots, {samples} samples; "
                  f"{args.against} {old[0]:.2f} s, this tree {new[0]:.2f} s)", flush=True)
    print(f"{len(specs) - differ} of {len(specs)} plans the same; load average now: {os.getloadavg()[0]:.1f}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
