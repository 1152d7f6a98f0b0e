"""The last re-timing: each scene planned with it off (``retime_sweeps: 0``) and on (the default), side by side.

Run: ``.venv/bin/python bench/steady_speeds.py [--rooms 10:1 25:1 25:3 50:1] [--no-config]``

For each scene (the shipped ``config/mixed_speeds.yaml``, a robot of 0.5 m/s behind one of 0.08 m/s
through a corridor, ``config/dense_room.yaml`` and ``config/warehouse_aisles.yaml``, and the seeded rooms of
``bench/fleet_scenes.py``) the planner runs twice in this process, the same scenario and seed, once
with ``retime_sweeps: 0`` (no slowed robot re-timed against the others' final motions) and once with
the default (re-timed, speeds held steady), and this prints the planned makespan and sum of arrivals
[s], the fleet's speed changes in all (the sum over robots of
:func:`mrnav_planner.fleet.steady_speeds.speed_variation` [m/s]), the largest acceleration of any
reference [m/s^2], the re-timings kept (and of them those arriving earlier) and the planning wall
time. The pass keeps a new motion only when it arrives no later, so neither cost may grow (the script
exits 1 if one does). The
machine is shared: the load average is printed at the start and the end; compare the two columns of one
run, not seconds across runs.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402

import fleet_scenes  # noqa: E402
from fleet_speed import parse_rooms  # noqa: E402
from mrnav_sim.model.scenario import load_scenario, parse_scenario  # noqa: E402
from mrnav_planner.config import PlannerConfig  # noqa: E402
from mrnav_planner.fleet.steady_speeds import speed_variation  # noqa: E402
from mrnav_planner.planner import plan  # noqa: E402

CONFIG = HERE.parent / "config"


def figures(scn, p) -> dict:
    """The plan's makespan and sum of arrivals [s], speed changes in all [m/s] and largest acceleration [m/s^2]."""
    dt = scn.sample_time
    xy = [np.column_stack([r.reference.x, r.reference.y]) for r in p.robots]
    acc = max(float(np.abs(np.diff(np.hypot(*np.diff(m, axis=0).T))).max(initial=0.0)) for m in xy) / dt ** 2
    return {"makespan": max(r.reference.t[-1] for r in p.robots), "sum": sum(r.reference.t[-1] for r in p.robots),
            "changes": sum(speed_variation(m, dt) for m in xy), "acc": acc,
            "kept": next((n.split(" re-timings")[0] + ", " + n.split(" kept, ")[1].split(" arriving")[0] + " earlier"
                          for n in p.notes if " re-timings of slowed robots " in n), "0")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="The last re-timing: every scene planned with retime_sweeps 0 and with the "
                                             "default, side by side (see the module docstring).")
    ap.add_argument("--rooms", nargs="*", default=["10:1", "25:1", "25:3", "50:1"], metavar="ROBOTS:SEED",
                    help="seeded rooms of bench/fleet_scenes.py (default: 10:1 25:1 25:3 50:1)")
    ap.add_argument("--no-config", action="store_true", help="leave out the shipped scenes (config/)")
    args = ap.parse_args(argv)
    rooms = parse_rooms(args.rooms)
    if rooms is None:
        return 2
    scenes = [] if args.no_config else [("mixed speeds", load_scenario(CONFIG / "mixed_speeds.yaml")),
                                        ("dense room", load_scenario(CONFIG / "dense_room.yaml")),
                                        ("warehouse aisles", load_scenario(CONFIG / "warehouse_aisles.yaml"))]
    scenes += [(f"room {n}, seed {s}", parse_scenario(fleet_scenes.room(n, 5 + (s * 5) % 11, s))) for n, s in rooms]
    print(f"load average at start: {os.getloadavg()[0]:.1f}", flush=True)
    print("| scene | robots | makespan [s] off / on | sum of arrivals [s] off / on | speed changes [m/s] off / on "
          "| largest acceleration [m/s^2] off / on | re-timings kept | planning [s] off / on |")
    print("|---|---|---|---|---|---|---|---|")
    grew = False
    default = PlannerConfig()
    for name, scn in scenes:
        got, secs = [], []
        for cfg in (PlannerConfig(retime_sweeps=0), default):
            t0 = time.perf_counter()
            p = plan(scn, config=cfg)
            secs.append(time.perf_counter() - t0)
            got.append(figures(scn, p))
        off, on = got
        grew |= on["makespan"] > off["makespan"] + 1e-9 or on["sum"] > off["sum"] + 1e-9
        print(f"| {name} | {len(scn.robots)} | {off['makespan']:.1f} / {on['makespan']:.1f} | {off['sum']:.1f} / "
              f"{on['sum']:.1f} | {off['changes']:.2f} / {on['changes']:.2f} | {off['acc']:.3f} / {on['acc']:.3f} | "
              f"{on['kept']} | {secs[0]:.2f} / {secs[1]:.2f} |", flush=True)
    print(f"load average at end: {os.getloadavg()[0]:.1f}")
    if grew:
        print("error: a cost grew with the re-timing", file=sys.stderr)
    return 1 if grew else 0


if __name__ == "__main__":
    sys.exit(main())
