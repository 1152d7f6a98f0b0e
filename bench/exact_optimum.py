"""Exact shortest path among obstacles inflated by R = radius + clearance (benchmark reference only).

The free space is the workspace shrunk by R minus the union of the obstacles
grown by a disc of radius R. Its shortest paths are made of straight segments
tangent to "circles" and arcs on them; the circles are every circle obstacle
grown by R and a circle of radius R around every polygon vertex (the rounded
corners of a grown polygon; its straight grown edges are common tangents of
two neighbouring vertex circles). This module builds that tangent graph:

* nodes: tangent points with a direction of travel around their circle
  (clockwise or counter-clockwise), plus start and goal (circles of radius 0);
* segment edges: every common tangent (outer and inner) of every pair of
  circles that keeps distance >= R from every obstacle, checked exactly with
  :mod:`mrnav_sim.model.geometry` (segment-to-circle/polygon distances), and stays
  inside the shrunk workspace;
* arc edges: between angularly neighbouring tangent points on a circle, in
  the direction of travel, when points sampled every 2 mm on the arc keep
  distance >= R (1e-7 m tolerance) from every obstacle and wall;

and runs Dijkstra. The result is the true optimum with arcs (to the 2 mm
arc sampling of the arc check and floating-point tolerance), not a
polygonised approximation. Used only by bench/planning.py, never by the planner.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from mrnav_sim.model.geometry import Circle, min_segment_distance, min_signed_distance, wall_distance

TOL = 1e-7


def _circles(obstacles, R):
    out = []
    for ob in obstacles:
        if isinstance(ob, Circle):
            out.append((np.asarray(ob.center, float), ob.radius + R))
        else:
            for v in np.asarray(ob.vertices, float):
                out.append((v, R))
    return out


def _tangents(c1, r1, c2, r2):
    """Common tangents as (p1, p2) pairs from circle 1 to circle 2 (outer and inner)."""
    d = c2 - c1
    dist = math.hypot(*d)
    res = []
    if dist < 1e-12:
        return res
    v = d / dist
    for s in (1.0, -1.0):
        r2s = s * r2
        c = (r1 - r2s) / dist
        if c * c > 1.0:
            continue
        h = math.sqrt(max(0.0, 1.0 - c * c))
        for k in (1.0, -1.0):
            n = np.array([v[0] * c - k * h * v[1], v[1] * c + k * h * v[0]])
            res.append((c1 + r1 * n, c2 + r2s * n))
        if r1 == 0.0 and r2 == 0.0:
            break
    return res


def shortest_path(bounds, obstacles, R, start, goal):
    """Length [m] and polyline (with arcs sampled) of the exact optimum, or (inf, None)."""
    obstacles = list(obstacles)
    circles = _circles(obstacles, R) + [(np.asarray(start, float), 0.0), (np.asarray(goal, float), 0.0)]
    i_start, i_goal = len(circles) - 2, len(circles) - 1
    segs_a, segs_b, ci, cj = [], [], [], []
    for i in range(len(circles)):
        for j in range(i + 1, len(circles)):
            for p, q in _tangents(circles[i][0], circles[i][1], circles[j][0], circles[j][1]):
                segs_a.append(p); segs_b.append(q); ci.append(i); cj.append(j)
    a = np.asarray(segs_a); b = np.asarray(segs_b)
    ok = (wall_distance(bounds, a) >= R - TOL) & (wall_distance(bounds, b) >= R - TOL)
    if obstacles:
        ok &= min_segment_distance(obstacles, a, b) >= R - TOL
    # node table: (circle, point, orientation)
    nodes = []          # (circle index, angle, orientation, point)
    edges = []          # (u, v, w)
    index = {}

    def node(ic, p, o):
        key = (ic, round(float(p[0]), 10), round(float(p[1]), 10), o)
        if key not in index:
            index[key] = len(nodes)
            c, r = circles[ic]
            nodes.append((ic, math.atan2(p[1] - c[1], p[0] - c[0]) if r > 0 else 0.0, o, p))
        return index[key]

    def orient(ic, p, d):
        c, r = circles[ic]
        if r == 0.0:
            return 0
        return 1 if (p[0] - c[0]) * d[1] - (p[1] - c[1]) * d[0] > 0 else -1

    for k in np.flatnonzero(ok):
        p, q, i, j = a[k], b[k], ci[k], cj[k]
        d = q - p
        w = float(math.hypot(*d))
        u1, v1 = node(i, p, orient(i, p, d)), node(j, q, orient(j, q, d))
        u2, v2 = node(j, q, orient(j, q, -d)), node(i, p, orient(i, p, -d))
        edges.append((u1, v1, w)); edges.append((u2, v2, w))
    # arcs between angular neighbours
    by_circle: dict = {}
    for n_id, (ic, ang, o, p) in enumerate(nodes):
        if circles[ic][1] > 0:
            by_circle.setdefault((ic, o), []).append((ang, n_id))
    for (ic, o), items in by_circle.items():
        c, r = circles[ic]
        items.sort()
        m = len(items)
        for t in range(m):
            a0, n0 = items[t]
            a1, n1 = items[(t + 1) % m]
            span = (a1 - a0) % (2 * math.pi) if m > 1 else 0.0
            if span <= 0:
                continue
            ns = max(2, int(span * r / 0.002) + 1)
            th = a0 + np.linspace(0, span, ns)
            pts = c + r * np.column_stack([np.cos(th), np.sin(th)])
            good = np.all(wall_distance(bounds, pts) >= R - TOL)
            if good and obstacles:
                good = bool(np.all(min_signed_distance(obstacles, pts) >= R - 1e-6))
            if good:
                w = span * r
                if o == 1:
                    edges.append((n0, n1, w))   # counter-clockwise: increasing angle
                else:
                    edges.append((n1, n0, w))   # clockwise: decreasing angle
    s_nodes = [k for k, n in enumerate(nodes) if n[0] == i_start]
    g_nodes = [k for k, n in enumerate(nodes) if n[0] == i_goal]
    if not s_nodes or not g_nodes:
        return math.inf, None
    n = len(nodes)
    best_w: dict = {}
    for u, v, w in edges:  # coo_matrix would add duplicate entries up: keep the shortest
        if u != v and w < best_w.get((u, v), math.inf):
            best_w[(u, v)] = w
    e = np.asarray([(u, v, w) for (u, v), w in best_w.items()])
    graph = coo_matrix((e[:, 2] + 1e-15, (e[:, 0].astype(int), e[:, 1].astype(int))), shape=(n, n)).tocsr()
    dist, pred = dijkstra(graph, directed=True, indices=s_nodes[0], return_predecessors=True)
    best = min(g_nodes, key=lambda k: dist[k])
    if not np.isfinite(dist[best]):
        return math.inf, None
    chain = [best]
    while chain[-1] != s_nodes[0]:
        chain.append(pred[chain[-1]])
    pts = [nodes[k][3] for k in chain[::-1]]
    return float(dist[best]), np.asarray(pts)
