"""Planning on an occupancy-grid map: the map's cells one by one against blocks of them (``map_block``), side by side.

Run: ``.venv/bin/python bench/map_blocks.py [--blocks 0 0.1 0.2] [--seed N]``

A SLAM-like map is generated with a fixed seed (a 20 m x 15 m map at 5 cm: a grey unknown outside, the mapped
area's ragged boundary, four rooms joined by doors, 12 pieces of furniture, 0.1 % speckle in the free space; written
as map_server's YAML + PGM into a temporary folder) with four robots crossing it corner to corner. For each
``map_block`` the same scenario is planned in a child process: printed per setting are the map's rectangles, the
planning wall time [s], the child's peak resident memory [MB], the makespan and the sum of arrival times [s], and
the load average. ``map_block: 0`` takes every cell as it is; a block is blocked when any of its cells is (the
obstacles only grow), see ``mrnav_sim.model.occupancy_map``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

RESOLUTION = 0.05  # [m] per cell
ORIGIN = (-1.0, -1.0)  # [m]
ROBOTS = [((1.5, 1.5), (16.5, 11.5)), ((16.5, 11.5), (1.5, 1.5)), ((1.5, 11.5), (16.5, 1.5)), ((16.5, 1.5), (1.5, 11.5))]

CHILD = """
import resource, sys, time
from mrnav_sim.model.scenario import load_scenario
from mrnav_planner.planner import plan
scn = load_scenario(sys.argv[1])
t = time.perf_counter()
p = plan(scn)
wall = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print("RESULT", len(scn.obstacles), wall, rss, max(r.reference.t[-1] for r in p.robots),
      sum(r.reference.t[-1] for r in p.robots))
"""


def slam_like_map(seed: int) -> np.ndarray:
    """The image (H, W) uint8 of the generated map, top row first, as map_saver writes it (254 free, 0 occupied,
    205 unknown)."""
    rng = np.random.default_rng(seed)
    h, w = 300, 400
    img = np.full((h, w), 205, np.uint8)
    free = np.zeros((h, w), bool)
    free[20:280, 20:380] = True
    walls = np.zeros((h, w), bool)
    walls[20:280, 200:203] = True
    walls[120:150, 200:203] = False
    walls[150:153, 20:200] = True
    walls[150:153, 90:120] = False
    walls[150:153, 203:380] = True
    walls[150:153, 300:330] = False
    for _ in range(12):
        r, c = rng.integers(30, 260), rng.integers(30, 360)
        walls[r:r + rng.integers(8, 25), c:c + rng.integers(8, 25)] = True
    around = np.zeros((h, w), bool)  # the robots' starts and goals kept free
    for (x, y), _ in ROBOTS:
        c, r = int((x - ORIGIN[0]) / RESOLUTION), h - 1 - int((y - ORIGIN[1]) / RESOLUTION)
        around[r - 12:r + 12, c - 12:c + 12] = True
    walls &= ~around
    img[free] = 254
    border = np.zeros((h, w), bool)
    border[18:282, 18:382] = True
    border[22:278, 22:378] = False
    img[border & (rng.random((h, w)) < 0.7)] = 0
    img[walls] = 0
    img[free & ~walls & ~around & (rng.random((h, w)) < 0.001)] = 0
    return img


def write_case(folder: Path, seed: int, block: float) -> Path:
    """Write the map (once) and a scenario with ``map_block: block`` into ``folder``; the scenario's path."""
    pgm = folder / "slam.pgm"
    if not pgm.exists():
        img = slam_like_map(seed)
        pgm.write_bytes(b"P5\n%d %d\n255\n" % (img.shape[1], img.shape[0]) + img.tobytes())
        (folder / "slam.yaml").write_text(yaml.safe_dump({
            "image": "slam.pgm", "resolution": RESOLUTION, "origin": [*ORIGIN, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}))
    path = folder / f"scenario_{block:g}.yaml"
    path.write_text(yaml.safe_dump({
        "name": f"slam-like-block-{block:g}", "map": "slam.yaml", "map_block": block,
        "robots": [{"name": f"robot{i + 1}", "start": list(s), "goal": list(g)} for i, (s, g) in enumerate(ROBOTS)]},
        sort_keys=False))
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--blocks", type=float, nargs="+", default=[0.0, 0.1, 0.2], metavar="M",
                   help="map_block values to compare [m] (default: 0 0.1 0.2)")
    p.add_argument("--seed", type=int, default=3, help="seed of the generated map (default 3)")
    args = p.parse_args(argv)
    if any(b < 0 for b in args.blocks):
        p.error("--blocks: values must be >= 0")
    print(f"load average {os.getloadavg()[0]:.1f} at the start")
    print(f"{'map_block [m]':>14} {'rectangles':>10} {'time [s]':>9} {'peak RSS [MB]':>14} {'makespan [s]':>13} "
          f"{'sum of arrivals [s]':>20}")
    with tempfile.TemporaryDirectory(prefix="mrnav-map-blocks-") as tmp:
        for block in args.blocks:
            scenario = write_case(Path(tmp), args.seed, block)
            out = subprocess.run([sys.executable, "-c", CHILD, str(scenario)], capture_output=True, text=True)
            line = next((ln for ln in out.stdout.splitlines() if ln.startswith("RESULT")), None)
            if out.returncode != 0 or line is None:
                print(f"{block:>14g} failed: {(out.stderr or out.stdout).strip().splitlines()[-1:]}")
                continue
            n, wall, rss, makespan, soc = line.split()[1:]
            print(f"{block:>14g} {int(n):>10d} {float(wall):>9.2f} {float(rss):>14.0f} {float(makespan):>13.1f} "
                  f"{float(soc):>20.1f}", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
