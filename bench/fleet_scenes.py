"""Seeded benchmark families of bench/fleet.py as scenario documents (the YAML schema as dicts).

Families: antipodal circle swaps (open, or with a central pillar), rotations (each robot to the next
one's start), corridors 0.8 to 1.2 m wide with or without a passing bay, four-way junctions, random
10 m x 10 m rooms (named ``room-<robots>-<obstacles>-<seed>``). Every document is validated by
:func:`mrnav_sim.model.scenario.parse_scenario`.

Run alone it lists the instances or writes one as a scenario file for ``plan`` and ``bringup``:
``.venv/bin/python bench/fleet_scenes.py --list [--more-rooms | --swaps]``,
``.venv/bin/python bench/fleet_scenes.py --write junction-8 junction.yaml``.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from mrnav_planner.randmaps import random_document

ROBOT = {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2, "max_wheel_speed": 1.0}


def _doc(name: str, size: tuple, robots: list, obstacles: list) -> dict:
    return {"name": name, "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": size[0], "ymax": size[1]},
            "sample_time": 0.1, "robot": dict(ROBOT), "clearance": 0.05, "nominal_speed": 0.15,
            "obstacles": obstacles, "robots": robots}


def _r(p) -> list:
    return [round(float(p[0]), 4), round(float(p[1]), 4)]


def circle_swap(n: int, pillar: bool = False) -> dict:
    """``n`` robots on a circle, each to the antipodal point; circle radius keeps 0.6 m between neighbours."""
    radius = max(1.5, 0.6 * n / (2 * math.pi))
    size = 2 * radius + 1.4
    c = np.array([size / 2, size / 2])
    robots = []
    for i in range(n):
        a = 2 * math.pi * i / n
        p = c + radius * np.array([math.cos(a), math.sin(a)])
        robots.append({"name": f"robot{i + 1}", "start": _r(p), "goal": _r(2 * c - p)})
    obs = [{"type": "circle", "center": _r(c), "radius": round(0.25 * radius, 3)}] if pillar else []
    return _doc(f"circle-swap-{n}{'-pillar' if pillar else ''}", (size, size), robots, obs)


def rotation(n: int) -> dict:
    """``n`` robots on a circle, each to the next robot's start (counter-clockwise)."""
    radius = max(1.0, 0.6 * n / (2 * math.pi))
    size = 2 * radius + 1.4
    c = np.array([size / 2, size / 2])
    pts = [c + radius * np.array([math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)]) for i in range(n)]
    robots = [{"name": f"robot{i + 1}", "start": _r(pts[i]), "goal": _r(pts[(i + 1) % n])} for i in range(n)]
    return _doc(f"rotation-{n}", (size, size), robots, [])


def corridor(width: float, bay: bool) -> dict:
    """Two robots entering a ``width`` m corridor (6 m long) from opposite ends; optional bay in the middle."""
    length, room = 6.0, 1.5
    size = (length + 2 * room, 4.0)
    y0, y1 = 2.0 - width / 2, 2.0 + width / 2
    obs = [{"type": "rectangle", "min": [room, 0.0], "max": [room + length, y0]},
           {"type": "rectangle", "min": [room, y1], "max": [room + length, 4.0]}]
    if bay:  # a 1 m x 0.6 m bay on the upper wall, middle of the corridor
        mid = room + length / 2
        obs[1] = {"type": "rectangle", "min": [room, y1], "max": [mid - 0.5, 4.0]}
        obs.append({"type": "rectangle", "min": [mid + 0.5, y1], "max": [room + length, 4.0]})
        obs.append({"type": "rectangle", "min": [mid - 0.5, y1 + 0.6], "max": [mid + 0.5, 4.0]})
    robots = [{"name": "robot1", "start": [0.6, 2.0], "goal": [size[0] - 0.6, 2.0]},
              {"name": "robot2", "start": [size[0] - 0.6, 2.0], "goal": [0.6, 2.0]}]
    return _doc(f"corridor-{width:g}{'-bay' if bay else ''}", size, robots, obs)


def junction(per_arm: int = 1) -> dict:
    """A four-way junction of 1.4 m wide arms; ``per_arm`` robots per arm, each crossing to the opposite arm."""
    size, w = 8.0, 1.4
    lo, hi = (size - w) / 2, (size + w) / 2
    obs = [{"type": "rectangle", "min": [0.0, 0.0], "max": [lo, lo]},
           {"type": "rectangle", "min": [hi, 0.0], "max": [size, lo]},
           {"type": "rectangle", "min": [0.0, hi], "max": [lo, size]},
           {"type": "rectangle", "min": [hi, hi], "max": [size, size]}]
    robots = []
    c = size / 2
    k = 0
    for a in range(4):
        d = np.array([math.cos(a * math.pi / 2), math.sin(a * math.pi / 2)])
        side = np.array([-d[1], d[0]])
        for j in range(per_arm):
            off = (j - (per_arm - 1) / 2) * 0.4
            p = np.array([c, c]) + d * (c - 0.5 - 0.5 * (j // 3)) + side * off
            q = np.array([c, c]) - d * (c - 0.5 - 0.5 * (j // 3)) + side * off
            k += 1
            robots.append({"name": f"robot{k}", "start": _r(p), "goal": _r(q)})
    return _doc(f"junction-{4 * per_arm}", (size, size), robots, obs)


def room(n: int, obstacles: int, seed: int) -> dict:
    """A random 10 m x 10 m room with ``n`` robots and ``obstacles`` obstacles (seeded)."""
    doc = random_document(seed, size=10.0, robots=n, obstacles=obstacles)
    doc["name"] = f"room-{n}-{obstacles}-{seed}"
    return doc


def doorway(pairs: int) -> dict:
    """``pairs`` (at most 5) pairs of robots swapping places through one 0.8 m doorway in a wall across a 10 m x 6 m
    room: w<k> starts west on row k (y = k m), e<k> east on it, and each goes to the start of the other side's robot
    of row pairs + 1 - k (one pair: a plain swap; ``config/doorway_swaps.yaml`` is ``doorway(5)``)."""
    west = [(1.0 if k % 2 else 2.0, float(k)) for k in range(1, pairs + 1)]
    east = [(10.0 - x, y) for x, y in west]
    robots = []
    for k in range(pairs):
        robots.append({"name": f"w{k + 1}", "start": list(west[k]), "goal": list(east[pairs - 1 - k])})
        robots.append({"name": f"e{k + 1}", "start": list(east[k]), "goal": list(west[pairs - 1 - k])})
    obs = [{"type": "rectangle", "min": [4.9, 0.0], "max": [5.1, 2.6]},
           {"type": "rectangle", "min": [4.9, 3.4], "max": [5.1, 6.0]}]
    return _doc(f"doorway-swaps-{pairs}", (10.0, 6.0), robots, obs)


def mirrored_grid(side: int, spacing: float, centre: bool = True) -> dict:
    """A ``side`` x ``side`` grid of robots ``spacing`` m apart in a 5 m x 5 m room, each to the point mirrored
    through the grid's centre (the centre robot of an odd grid stays, or is left out with ``centre`` False)."""
    c = 2.5
    pts = [(c + spacing * (i - (side - 1) / 2), c + spacing * (j - (side - 1) / 2))
           for i in range(side) for j in range(side)]
    if not centre:
        pts = [p for p in pts if math.dist(p, (c, c)) > 1e-9]
    robots = [{"name": f"g{k + 1}", "start": _r(p), "goal": _r((2 * c - p[0], 2 * c - p[1]))} for k, p in enumerate(pts)]
    return _doc(f"mirrored-grid-{side}x{side}-{spacing:g}{'' if centre else '-no-centre'}", (5.0, 5.0), robots, [])


def tee_junction(east: bool = False) -> dict:
    """A T-junction of 0.6 m corridors (one robot wide, ``config/tee_junction.yaml``'s): a and b swap the ends of
    the 8 m east-west corridor, c and d swap c's place at the end of the 3.2 m stem and d's in the corridor, 0.5 m
    from the west end (``east``: from the east end)."""
    obs = [{"type": "rectangle", "min": [0.0, 0.0], "max": [8.0, 1.2]},
           {"type": "rectangle", "min": [0.0, 1.8], "max": [3.7, 5.0]},
           {"type": "rectangle", "min": [4.3, 1.8], "max": [8.0, 5.0]}]
    d = [6.5, 1.5] if east else [1.0, 1.5]
    robots = [{"name": "a", "start": [0.5, 1.5], "goal": [7.5, 1.5]}, {"name": "b", "start": [7.5, 1.5], "goal": [0.5, 1.5]},
              {"name": "c", "start": [4.0, 4.5], "goal": d}, {"name": "d", "start": d, "goal": [4.0, 4.5]}]
    return _doc(f"tee-junction-{'east' if east else 'west'}", (8.0, 5.0), robots, obs)


def swaps() -> list:
    """(family, document) pairs of fleets whose goals are other robots' starts and share their way out, beyond the
    families (not well formed: the planner may need its two phases, fleet/step_aside.py, or to move one robot at a
    time, one_at_a_time.py)."""
    return [("doorway swaps", doorway(p)) for p in (1, 3, 5)] + \
        [("mirrored grids", mirrored_grid(2, 0.36)), ("mirrored grids", mirrored_grid(3, 0.5, centre=False)),
         ("mirrored grids", mirrored_grid(3, 0.8)), ("mirrored grids", mirrored_grid(4, 0.36)),
         ("T-junction", tee_junction()), ("T-junction", tee_junction(east=True))]


GROUPS = {"random rooms (10, 25 and 50 robots)": ("room 10", "room 25", "room 50")}
"""One family of the issue's list (#8: "random rooms of 10 x 10 m with 10, 25 and 50 robots"), as the circle swaps
of 4 to 32 robots are one: the rows of its sizes, together (the table keeps a row per size too)."""


MORE_ROOMS = ((25, range(4, 12)), (50, range(3, 7)))
"""Room sizes and seeds of :func:`more_rooms` (none of them in :func:`families`)."""


def more_rooms() -> list:
    """(family, document) pairs of more random rooms (``MORE_ROOMS``: 8 of 25 robots, 4 of 50), generated as
    :func:`families`' rooms are: how the planner does beyond the main table's few rooms per size."""
    return [(f"room {n}, seeds {seeds[0]}-{seeds[-1]}", room(n, 5 + (s * 5) % 11, s))
            for n, seeds in MORE_ROOMS for s in seeds]


def families() -> list:
    """(family, document) pairs of the whole benchmark, in a fixed order."""
    out = []
    for n in (4, 8, 16, 32):
        out.append(("circle swap", circle_swap(n)))
        out.append(("circle swap + pillar", circle_swap(n, pillar=True)))
    for n in (4, 8, 12):
        out.append(("rotation", rotation(n)))
    for w in (0.8, 1.0, 1.2):
        out.append(("corridor", corridor(w, False)))
        out.append(("corridor + bay", corridor(w, True)))
    out.append(("junction", junction(1)))
    out.append(("junction", junction(2)))
    for n, seeds in ((10, (1, 2, 3)), (25, (1, 2, 3)), (50, (1, 2))):
        for s in seeds:
            out.append((f"room {n}", room(n, 5 + (s * 5) % 11, s)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="List bench/fleet.py's instances, or write one as a scenario YAML file.")
    ap.add_argument("--list", action="store_true", help="print every instance's name, family and robot count")
    ap.add_argument("--write", nargs=2, metavar=("NAME", "FILE"), help="write the instance named NAME (exactly) to FILE")
    ap.add_argument("--more-rooms", action="store_true", help="the instances of bench/fleet.py --more-rooms instead")
    ap.add_argument("--swaps", action="store_true", help="the instances of bench/fleet.py --swaps instead")
    args = ap.parse_args(argv)
    if not args.list and not args.write:
        ap.error("give --list or --write NAME FILE")
    cases = more_rooms() if args.more_rooms else swaps() if args.swaps else families()
    if args.list:
        for family, doc in cases:
            print(f"{doc['name']:24s} {family:24s} {len(doc['robots'])} robots")
    if args.write:
        name, out = args.write
        docs = {doc["name"]: doc for _family, doc in cases}
        if name not in docs:
            hint = "" if args.more_rooms or name not in {d["name"] for _f, d in more_rooms()} else \
                " (it is one of --more-rooms: add that flag)"
            ap.error(f"no instance {name!r}{hint}; one of: {', '.join(docs)}")
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_args import writable_file

        problem = writable_file("--write", out)
        if problem:
            ap.error(problem)
        import yaml

        Path(out).write_text(yaml.safe_dump(docs[name], sort_keys=False), encoding="utf-8")
        print(f"wrote {out} ({name}, {len(docs[name]['robots'])} robots)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
