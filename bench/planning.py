"""Benchmark: QOPSO against the exact optimum, OMPL and a grid planner, side by side in one run.

Run::

    .venv/bin/pip install --no-deps -r requirements/bench-planning.txt
    .venv/bin/python bench/planning.py [--per-size 7] [--markdown FILE] [--json FILE]

Maps: ``config/paper_three_robots.yaml`` (3 robots) and ``--per-size`` seeded
random maps (circles, rectangles, convex polygons) of each of 5 m, 7 m and 10 m
(:mod:`mrnav_planner.randmaps`, one robot each; maps with no path, or whose
straight start-goal line is already free, are replaced by the next seed, so
every robot has to go around something, as in the paper's mission).

Planners, all on the same problem (centre path keeping radius + clearance from
every obstacle and wall):

* ``QOPSO``: :func:`mrnav_planner.planner.plan`; length of the published timed
  reference polyline; time = the robot's planning time.
* ``optimum``: exact shortest path with arcs (``bench/exact_optimum.py``:
  tangent graph over obstacles grown by R, arcs included). The reference of
  every ratio.
* ``visgraph-poly``: ``extremitypathfinder`` on the grown obstacles replaced by
  circumscribed 64-gons (polygon vertices grown by 64-gon arcs), an upper bound
  of the optimum; only where these polygons do not overlap each other or the
  shrunk workspace border (the package needs disjoint holes), else ``n/a``.
* ``RRT*``, ``AORRTC``, ``BIT*`` from OMPL (``ompl`` on PyPI) with 0.1 s and 1 s
  budgets, path-length objective, unsimplified solution. State validity: a
  1 cm grid of exact distances, nearest node, distance >= R + 0.71 cm (so the
  state itself is safe); motion check resolution 2 mm.
* ``Theta*``: our Lazy Theta* (this file) on a 2 cm grid of exact distances,
  line of sight sampled every 1 cm with bilinear interpolation (>= R + 2 mm).

Every path is then checked exactly (``mrnav_planner.path.clearance.exact_clearance``);
the ``free`` column says whether it keeps R (1e-6 m tolerance).
"""
from __future__ import annotations

import argparse
import heapq
import importlib
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from exact_optimum import shortest_path  # noqa: E402

from mrnav_sim.model.geometry import min_signed_distance  # noqa: E402
from mrnav_sim.model.scenario import load_scenario  # noqa: E402
from mrnav_planner.path.clearance import SafeModel, exact_clearance, polyline_length  # noqa: E402
from mrnav_planner.planner import PlanningError, plan  # noqa: E402
from mrnav_planner.randmaps import random_scenario  # noqa: E402

REPO = HERE.parent


# ------------------------------------------------------------------ distance grid
class DistanceGrid:
    """Exact signed distance to the obstacles (and walls) sampled on a square grid of step ``h`` [m]."""

    def __init__(self, scn, h: float):
        xmin, ymin, xmax, ymax = scn.workspace.bounds
        self.h, self.x0, self.y0 = h, xmin, ymin
        self.nx = int(round((xmax - xmin) / h)) + 1
        self.ny = int(round((ymax - ymin) / h)) + 1
        xs = xmin + h * np.arange(self.nx)
        ys = ymin + h * np.arange(self.ny)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        d = np.minimum.reduce([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]])
        if scn.obstacles:
            out = np.empty(len(pts))
            for s in range(0, len(pts), 200000):
                out[s:s + 200000] = min_signed_distance(list(scn.obstacles), pts[s:s + 200000])
            d = np.minimum(d, out)
        self.d = d.reshape(self.nx, self.ny)
        self.flat = self.d.ravel().tolist()

    def nearest(self, x: float, y: float) -> float:
        i = int((x - self.x0) / self.h + 0.5)
        j = int((y - self.y0) / self.h + 0.5)
        if i < 0 or j < 0 or i >= self.nx or j >= self.ny:
            return -1.0
        return self.flat[i * self.ny + j]

    def bilinear(self, pts: np.ndarray) -> np.ndarray:
        u = (pts[:, 0] - self.x0) / self.h
        v = (pts[:, 1] - self.y0) / self.h
        i = np.clip(np.floor(u).astype(int), 0, self.nx - 2)
        j = np.clip(np.floor(v).astype(int), 0, self.ny - 2)
        fu, fv = u - i, v - j
        d = self.d
        return ((1 - fu) * (1 - fv) * d[i, j] + fu * (1 - fv) * d[i + 1, j] + (1 - fu) * fv * d[i, j + 1]
                + fu * fv * d[i + 1, j + 1])


# ------------------------------------------------------------------------ Theta*
def lazy_theta_star(grid: DistanceGrid, R: float, start, goal):
    """Lazy Theta* (Nash et al. 2010) on the grid nodes; returns the polyline (N, 2) or None."""
    h, ny = grid.h, grid.ny
    free = grid.d >= R

    def node(p):
        return int(round((p[0] - grid.x0) / h)), int(round((p[1] - grid.y0) / h))

    def pos(n):
        return np.array([grid.x0 + n[0] * h, grid.y0 + n[1] * h])

    def los(a, b):
        pa, pb = pos(a), pos(b)
        length = math.hypot(*(pb - pa))
        k = max(2, int(length / (0.5 * h)) + 2)
        t = np.linspace(0.0, 1.0, k)[:, None]
        return bool(np.all(grid.bilinear(pa + t * (pb - pa)) >= R + 0.002))

    s, g = node(start), node(goal)
    if not (free[s] and free[g]):
        return None

    def dist(a, b):
        return math.hypot(a[0] - b[0], a[1] - b[1])

    gcost = {s: 0.0}
    parent = {s: s}
    closed = set()
    heap = [(dist(s, g), s)]
    nbrs = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
    nx = grid.nx
    while heap:
        _, cur = heapq.heappop(heap)
        if cur in closed:
            continue
        par = parent[cur]
        if par != cur and not los(par, cur):  # lazy: repair the parent from closed neighbours
            best, bp = math.inf, None
            for dx, dy in nbrs:
                nb = (cur[0] + dx, cur[1] + dy)
                if nb in closed and gcost[nb] + dist(nb, cur) < best:
                    best, bp = gcost[nb] + dist(nb, cur), nb
            gcost[cur], parent[cur] = best, bp
        closed.add(cur)
        if cur == g:
            break
        for dx, dy in nbrs:
            nb = (cur[0] + dx, cur[1] + dy)
            if nb[0] < 0 or nb[1] < 0 or nb[0] >= nx or nb[1] >= ny or nb in closed or not free[nb]:
                continue
            if dx and dy and not (free[cur[0] + dx, cur[1]] and free[cur[0], cur[1] + dy]):
                continue
            p = parent[cur]
            cand = gcost[p] + dist(p, nb)
            if cand < gcost.get(nb, math.inf):
                gcost[nb], parent[nb] = cand, p
                heapq.heappush(heap, (cand + dist(nb, g), nb))
    if g not in closed:
        return None
    chain = [g]
    while chain[-1] != s:
        chain.append(parent[chain[-1]])
    pts = [pos(n) for n in chain[::-1]]
    pts[0], pts[-1] = np.asarray(start, float), np.asarray(goal, float)
    return np.asarray(pts)


# -------------------------------------------------------------------------- OMPL
def ompl_planners():
    try:
        from ompl import base as ob, geometric as og, util as ou
    except Exception as exc:  # pragma: no cover - optional dependency
        print(f"# OMPL unavailable: {exc}", file=sys.stderr)
        return None
    try:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
    except Exception:
        try:
            ou.setLogLevel(ou.LOG_WARN)
        except Exception:
            pass
    return ob, og


def ompl_solve(mods, scn, grid, R, start, goal, planner_name, budget):
    ob, og = mods
    xmin, ymin, xmax, ymax = scn.workspace.bounds
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, xmin + R)
    bounds.setLow(1, ymin + R)
    bounds.setHigh(0, xmax - R)
    bounds.setHigh(1, ymax - R)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    margin = R + grid.h / math.sqrt(2.0)
    ss.setStateValidityChecker(lambda st: grid.nearest(st[0], st[1]) >= margin)
    a = space.allocState()
    a[0], a[1] = start
    b = space.allocState()
    b[0], b[1] = goal
    ss.setStartAndGoalStates(a, b)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.002 / space.getMaximumExtent())
    ss.getProblemDefinition().setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, planner_name)(si))
    t0 = time.perf_counter()
    ok = ss.solve(budget)
    elapsed = time.perf_counter() - t0
    if not ok or not ss.haveExactSolutionPath():
        return None, elapsed
    path = ss.getSolutionPath()
    return np.array([[s[0], s[1]] for s in path.getStates()]), elapsed


# ------------------------------------------------------------ extremitypathfinder
NOT_APPLICABLE = "n/a"
"""A peer's answer where its method does not apply to the map (a row's ``status``; not counted as unsolved)."""


def visgraph_available() -> bool:
    """True when ``extremitypathfinder`` imports (``requirements/bench-planning.txt``); else says so, once."""
    try:
        importlib.import_module("extremitypathfinder")
    except Exception as exc:  # pragma: no cover - optional dependency
        print(f"# extremitypathfinder unavailable ({exc}): no visgraph-poly rows", file=sys.stderr)
        return False
    return True


def visgraph_poly(scn, R, start, goal):
    """(path (K, 2) or None, seconds, status): status ``NOT_APPLICABLE`` where the grown polygons overlap each
    other or the shrunk border (the package needs disjoint holes), else None."""
    from extremitypathfinder import PolygonEnvironment

    model = SafeModel.build(scn.workspace.bounds, scn.obstacles, R, 64)
    polys = model.polygons
    for i, p in enumerate(polys):
        if not model.in_box(p).all():
            return None, 0.0, NOT_APPLICABLE
        others = [q for j, q in enumerate(polys) if j != i]
        if others:
            om = SafeModel._from_polygons(model.box, others, R)
            if not om.points_free(p).all() or not om.segments_free(p, np.roll(p, -1, 0)).all():
                return None, 0.0, NOT_APPLICABLE
    b = model.box
    boundary = [(b[0], b[1]), (b[2], b[1]), (b[2], b[3]), (b[0], b[3])]
    holes = [[tuple(v) for v in p[::-1]] for p in polys]  # clockwise holes
    t0 = time.perf_counter()
    try:
        env = PolygonEnvironment()
        env.store(boundary, holes, validate=False)
        path, length = env.find_shortest_path(tuple(start), tuple(goal))
    except Exception:
        return None, time.perf_counter() - t0, None
    elapsed = time.perf_counter() - t0
    if not path:
        return None, elapsed, None
    return np.asarray(path, dtype=float), elapsed, None


# ------------------------------------------------------------------------- main
def maps(per_size: int, allow_straight: bool = False):
    out = [load_scenario(REPO / "config" / "paper_three_robots.yaml")]
    for size in (5.0, 7.0, 10.0):
        seed, got = 0, 0
        while got < per_size:
            scn = random_scenario(seed, size, 1)
            seed += 1
            if not scn.robots:
                continue
            t = scn.robots[0]
            length, _ = shortest_path(scn.workspace.bounds, scn.obstacles, scn.safety_radius, t.start, t.goal)
            if math.isfinite(length) and (allow_straight or length > math.dist(t.start, t.goal) * (1 + 1e-6)):
                out.append(scn)
                got += 1
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-size", type=int, default=7, help="random maps per workspace size (default 7 -> 21)")
    ap.add_argument("--budgets", default="0.1,1.0", help="OMPL time budgets [s], comma-separated (default 0.1,1.0)")
    ap.add_argument("--theta-step", type=float, default=0.02, help="Theta* grid step [m]")
    ap.add_argument("--allow-straight", action="store_true",
                    help="keep random maps whose straight start-goal line is already free (skipped by default)")
    ap.add_argument("--no-ompl", action="store_true", help="leave OMPL's planners out")
    ap.add_argument("--no-theta", action="store_true", help="leave Lazy Theta* out (with --no-ompl: a run of seconds)")
    ap.add_argument("--markdown", default=None, help="also write the table as markdown here")
    ap.add_argument("--json", default=None, help="also write every row as JSON here")
    args = ap.parse_args(argv)
    try:
        budgets = [float(b) for b in args.budgets.split(",") if b.strip()]
    except ValueError:
        ap.error(f"--budgets wants comma-separated seconds, e.g. 0.1,1.0; got {args.budgets!r}")
    if not budgets or not all(math.isfinite(b) and b > 0 for b in budgets):
        ap.error(f"--budgets must be one or more finite seconds > 0, got {args.budgets!r}")
    if not (math.isfinite(args.theta_step) and args.theta_step > 0):
        ap.error(f"--theta-step must be a finite grid step > 0 [m], got {args.theta_step:g}")
    if args.per_size < 1:
        ap.error(f"--per-size must be at least 1, got {args.per_size}")
    from bench_args import writable_file

    for problem in (writable_file("--markdown", args.markdown), writable_file("--json", args.json)):
        if problem:  # before the run: found after it, the minutes of planning were lost
            ap.error(problem)
    mods = None if args.no_ompl else ompl_planners()
    visgraph = visgraph_available()
    rows = []
    for scn in maps(args.per_size, args.allow_straight):
        R = scn.safety_radius
        bounds = scn.workspace.bounds
        t0 = time.perf_counter()
        try:
            qp = plan(scn, seed=0)
        except PlanningError as exc:
            qp = None
            print(f"# QOPSO failed on {scn.name}: {exc}", file=sys.stderr)
        wall = time.perf_counter() - t0
        grid = DistanceGrid(scn, 0.01) if mods else None
        tgrid = None if args.no_theta else DistanceGrid(scn, args.theta_step)
        for k, task in enumerate(scn.robots):
            t1 = time.perf_counter()
            opt, opt_path = shortest_path(bounds, scn.obstacles, R, task.start, task.goal)
            results = [("optimum", opt_path, time.perf_counter() - t1)]
            if qp is not None:
                r = qp.robots[k]
                results.append(("QOPSO", r.reference.xy, r.planning_time_s))
            else:
                results.append(("QOPSO", None, wall))
            if visgraph:
                results.append(("visgraph-poly", *visgraph_poly(scn, R, task.start, task.goal)))
            if mods:
                for name, label in (("RRTstar", "RRT*"), ("AORRTC", "AORRTC"), ("BITstar", "BIT*")):
                    for b in budgets:
                        path, el = ompl_solve(mods, scn, grid, R, task.start, task.goal, name, b)
                        results.append((f"{label} {b:g}s", path, el))
            if tgrid is not None:
                t2 = time.perf_counter()
                path = lazy_theta_star(tgrid, R, task.start, task.goal)
                results.append((f"Theta* {100 * args.theta_step:g}cm", path, time.perf_counter() - t2))
            for name, path, el, *status in results:
                if path is None:
                    rows.append(dict(map=scn.name, robot=task.name, planner=name, length=None, ratio=None,
                                     time=el, free=None, status=(status or [None])[0]))
                    continue
                length = polyline_length(path) if name != "optimum" else opt
                free = exact_clearance(path, bounds, scn.obstacles) >= R - 1e-6 if name != "optimum" else True
                rows.append(dict(map=scn.name, robot=task.name, planner=name, length=length,
                                 ratio=length / opt, time=el, free=bool(free)))
            line = "  ".join(r["planner"] + "=" + ("-" if r["ratio"] is None else f"{100 * (r['ratio'] - 1):+.2f}%")
                             for r in rows if r["map"] == scn.name and r["robot"] == task.name)
            print(f"# {scn.name} {task.name}: {line}", file=sys.stderr, flush=True)
    table = render(rows)
    print(table)
    if args.markdown:
        Path(args.markdown).write_text(table + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    sys.stdout.flush()
    os._exit(0)  # skip interpreter teardown: the ompl wheel's nanobind bindings report leaks at exit


def render(rows) -> str:
    out = ["| map | robot | planner | length [m] | ratio to optimum | time [s] | collision-free |",
           "|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        length = "-" if r["length"] is None else f"{r['length']:.4f}"
        ratio = (r.get("status") or "no path") if r["ratio"] is None else f"{r['ratio']:.5f}"
        free = "-" if r["free"] is None else ("yes" if r["free"] else "NO")
        out.append(f"| {r['map']} | {r['robot']} | {r['planner']} | {length} | {ratio} | {r['time']:.3f} | {free} |")
    out += ["", "Summary per planner (ratios and times over the robots it solved; 'collision-free' counts exact checks; "
            "'solved' is out of the problems its method applies to, n/a the others):", "",
            "| planner | solved | collision-free | median ratio | worst ratio | median time [s] |",
            "|---|---:|---:|---:|---:|---:|"]
    names = list(dict.fromkeys(r["planner"] for r in rows))
    for name in names:
        every = [r for r in rows if r["planner"] == name]
        rs = [r for r in every if r.get("status") != NOT_APPLICABLE]
        na = f" ({len(every) - len(rs)} n/a)" if len(rs) < len(every) else ""
        ok = [r for r in rs if r["ratio"] is not None]
        if not ok:
            out.append(f"| {name} | 0/{len(rs)}{na} | - | - | - | - |")
            continue
        ratios = [r["ratio"] for r in ok]
        out.append(f"| {name} | {len(ok)}/{len(rs)}{na} | {sum(1 for r in ok if r['free'])}/{len(ok)} | "
                   f"{statistics.median(ratios):.5f} | {max(ratios):.5f} | "
                   f"{statistics.median(r['time'] for r in ok):.3f} |")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
