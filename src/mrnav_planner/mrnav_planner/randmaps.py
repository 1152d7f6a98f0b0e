"""Seeded random scenarios (circles, rectangles, convex polygons) for property tests and the benchmark.

``random_scenario(seed, size)`` returns a scenario document (the YAML schema as a
dict) and :func:`mrnav_sim.model.scenario.parse_scenario` validates it, so every
generated map is a valid scenario file.
"""
from __future__ import annotations

import math

import numpy as np

from mrnav_sim.model.geometry import Circle, Polygon, Rectangle, min_signed_distance, wall_distance
from mrnav_sim.model.scenario import Scenario, parse_scenario

from mrnav_planner.path.clearance import convex_hull


def random_document(seed: int, size: float = 7.0, robots: int = 1, obstacles: int | None = None) -> dict:
    """A random scenario document in a ``size`` x ``size`` m workspace (seeded)."""
    rng = np.random.default_rng(seed)
    scale = size / 7.0
    n_obs = obstacles if obstacles is not None else int(rng.integers(6, 11) * scale)
    obs = []
    for _ in range(n_obs):
        kind = ("circle", "rectangle", "polygon")[int(rng.integers(3))]
        c = rng.uniform(0.15 * size, 0.85 * size, 2)
        if kind == "circle":
            obs.append({"type": "circle", "center": [round(float(c[0]), 3), round(float(c[1]), 3)],
                        "radius": round(float(rng.uniform(0.2, 0.6) * scale), 3)})
        elif kind == "rectangle":
            half = rng.uniform(0.15, 0.6, 2) * scale
            lo, hi = c - half, c + half
            obs.append({"type": "rectangle", "min": [round(float(v), 3) for v in lo],
                        "max": [round(float(v), 3) for v in hi]})
        else:
            k = int(rng.integers(3, 7))
            ang = np.sort(rng.uniform(0, 2 * math.pi, k))
            rad = rng.uniform(0.25, 0.7, k) * scale
            pts = c + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
            hull = convex_hull(pts)
            if len(hull) < 3:
                continue
            obs.append({"type": "polygon", "vertices": [[round(float(x), 3), round(float(y), 3)] for x, y in hull]})
    doc = {"name": f"random-{size:g}m-{seed}", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": size, "ymax": size},
           "sample_time": 0.1, "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2,
                                         "max_wheel_speed": 1.0},
           "clearance": 0.05, "nominal_speed": 0.15, "obstacles": obs, "robots": []}
    shapes = []
    for o in obs:
        if o["type"] == "circle":
            shapes.append(Circle(center=tuple(o["center"]), radius=o["radius"]))
        elif o["type"] == "rectangle":
            shapes.append(Rectangle.from_corners(tuple(o["min"]), tuple(o["max"])))
        else:
            shapes.append(Polygon(vertices=tuple(tuple(v) for v in o["vertices"])))
    bounds = (0.0, 0.0, size, size)
    margin = 0.15 + 0.05 + 0.02
    chosen: list = []
    tries = 0
    while len(chosen) < 2 * robots and tries < 5000:
        tries += 1
        p = rng.uniform(0, size, 2)
        if wall_distance(bounds, p[None])[0] < margin:
            continue
        if shapes and min_signed_distance(shapes, p[None])[0] < margin:
            continue
        if any(np.hypot(*(p - q)) < 0.8 for q in chosen):
            continue
        if len(chosen) % 2 == 1 and np.hypot(*(p - chosen[-1])) < 0.5 * size:
            continue
        chosen.append(p)
    for i in range(len(chosen) // 2):
        s, g = chosen[2 * i], chosen[2 * i + 1]
        doc["robots"].append({"name": f"robot{i + 1}", "start": [round(float(s[0]), 3), round(float(s[1]), 3)],
                              "goal": [round(float(g[0]), 3), round(float(g[1]), 3)]})
    return doc


def random_scenario(seed: int, size: float = 7.0, robots: int = 1, obstacles: int | None = None) -> Scenario:
    """A validated random scenario (see :func:`random_document`)."""
    return parse_scenario(random_document(seed, size, robots, obstacles), f"<random seed {seed}>")
