"""Fleets no priority order places, solved one robot at a time on a roadmap (pebble motion).

In narrow ways the robots must use the few wide places in turn, in an order no priority order of the
space-time planner finds: at a T-junction of corridors one robot wide, a robot leaves the stem first,
another drives up into it, a third waits in the stem's mouth while two pass, then drives on. The
robot placed first never waits for those placed after it, and two phases (step aside, then drive) are
not enough when the stem must be emptied before it is used.

This module finds such an order as *pebble motion* on a roadmap of the free space: nodes along the
robots' solo paths and on lanes beside them (robots pass abreast where a corridor allows), in bays beside
them and on a grid (its points that fall on obstacles moved into the free space, so narrow corridors have
nodes too), edges where the straight segment between two
nodes is free. A *move* takes one robot along the roadmap to another node while every other robot
stands still, keeping ``distance`` from each of them on the way (node and segment); robots stand at
least ``reach`` apart where they stop (at their starts and goals, ``distance``). A weighted A* over
configurations (one node per robot; a move's cost is its length, the heuristic every robot's roadmap
distance to its goal) finds a sequence of moves from the starts to the goals. Each robot's
candidate stops in one configuration: as near its goal as it can get, its goal, and a few places
spread over what it can reach, those in the fewest other robots' ways first. The planner then plans
each move as a fleet plan of its own and joins them (:func:`mrnav_planner.planner.plan`), and the
waits are shortened where the others' motions allow.

Complete only up to the search's limits and the roadmap's resolution (``SPACING``): a fallback for small,
tight fleets (at most ``MAX_ROBOTS`` robots, ``MAX_NODES`` nodes), not a planner for rooms.

No ROS: the planner's obstacle model and numpy arrays in, moves out. Lengths in metres.
"""
from __future__ import annotations

import dataclasses
import heapq
import math
import time
from typing import Optional, Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from mrnav_sim.model.geometry import point_segment_distance

from mrnav_planner.path.clearance import SafeModel

SPACING = 0.2  # [m] roadmap nodes are at least this far apart (along paths, and the grid's step is twice it)
LINK = 3.5  # a node is linked to the nodes within this many SPACING of it whose segment to it is free
SHIFT = 0.15  # [m] a path's point that touches an obstacle is moved up to this far across the path
SLACK = 0.02  # [m] a node (but a start or goal) keeps this much more than the safety radius (and margin) from
# obstacles and walls: a path's samples round a corner touch it, and a segment between two of them cuts it
WEIGHT = 4.0  # the A*'s weight on its heuristic (> 1: a solution sooner, not the shortest)
BLOCKING = 3.0  # [m] the heuristic's cost of one robot standing in another's way
MOVE_COST = 0.5  # [m] added to each move's length (fewer moves: fewer plans to make and join)
STOPS = 8  # candidate stops of one robot in one configuration (besides its goal and its nearest to the goal)
MAX_ROBOTS = 16
MAX_NODES = 900
MAX_EXPANSIONS = 5000  # configurations expanded at least before the search gives up (each adds up to (STOPS + 2) x
# robots configurations)
MAX_CONFIGURATIONS = 400_000  # about the most configurations a search adds: a small fleet gets more expansions
SEARCH_TIME = 20.0  # [s] the search gives up after this long (its caller may give it less)
NONE_EXISTS = "no order of moves exists on the roadmap"  # :func:`solve`'s answer when it has tried every order


@dataclasses.dataclass(frozen=True)
class Roadmap:
    """Nodes (N, 2) [m] and undirected edges (E, 2) (node indices, lower first) of the free space; ``starts`` and
    ``goals`` (R,) the robots' nodes (a start and another robot's goal at one point are one node)."""

    nodes: np.ndarray
    edges: np.ndarray
    starts: tuple
    goals: tuple


@dataclasses.dataclass(frozen=True)
class Move:
    """One robot (scenario index) driving along ``path`` (node indices, first its node, last its stop) while the
    others stand still."""

    robot: int
    path: tuple


def _spread(model: SafeModel, xy: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` [m] along the polyline ``xy`` (K, 2) [m], its ends included; a point closer than
    ``SLACK`` to an obstacle or wall (a path round a corner touches it) is moved across the path, up to ``SHIFT``,
    to where it is farthest from them."""
    xy = np.asarray(xy, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    if s[-1] <= 0.0:
        return xy[:1]
    at = np.append(np.arange(0.0, s[-1], step), s[-1])
    pts = np.column_stack([np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])])
    close = np.flatnonzero(model.clearance_bound(pts, SLACK + 1.0) < SLACK)
    if len(close):
        head = np.gradient(pts, axis=0) if len(pts) > 1 else np.array([[1.0, 0.0]])
        normal = np.column_stack([-head[:, 1], head[:, 0]]) / np.maximum(np.hypot(*head.T), 1e-12)[:, None]
        offsets = np.linspace(-SHIFT, SHIFT, 13)
        for k in close:
            cand = pts[k] + offsets[:, None] * normal[k]
            room = np.where(model.points_free(cand), model.clearance_bound(cand, SLACK + 1.0), -np.inf)
            pts[k] = cand[int(np.argmax(room))]
    return pts


def _beside(xy: np.ndarray, step: float, offset: float) -> np.ndarray:
    """Points every ``step`` [m] along the polyline ``xy`` (K, 2) [m], each shifted ``offset`` [m] to its left and to
    its right: (2 P, 2) [m] (not checked against the obstacles here)."""
    xy = np.asarray(xy, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    if len(xy) < 2 or s[-1] <= 0.0:
        return np.zeros((0, 2))
    at = np.append(np.arange(0.0, s[-1], step), s[-1])
    pts = np.column_stack([np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])])
    head = np.gradient(pts, axis=0)
    normal = np.column_stack([-head[:, 1], head[:, 0]]) / np.maximum(np.hypot(*head.T), 1e-12)[:, None]
    return np.vstack([pts + offset * normal, pts - offset * normal])


def _node_ok(model: SafeModel, points: np.ndarray) -> np.ndarray:
    """(M,) bool: which ``points`` (M, 2) [m] may be roadmap nodes: free, ``SLACK`` clear of the grown obstacles."""
    return model.points_free(points) & (model.clearance_bound(points, SLACK + 1.0) >= SLACK)


SNAP_STEPS = 4  # a grid point off the free space looks for a node this many steps each way (SPACING / SNAP_STEPS)
MAX_SNAPPED = 5000  # grid points at most that look (a larger grid gives a roadmap beyond MAX_NODES anyway)


def _snapped(model: SafeModel, grid: np.ndarray) -> np.ndarray:
    """For each point of ``grid`` (G, 2) [m] that cannot be a node (:func:`_node_ok`), the point of its square of
    half-side ``SPACING`` that can and is farthest from the grown obstacles and walls (looked at every
    ``SPACING / SNAP_STEPS``): (S, 2) [m], S <= G. A corridor or bay narrower than the grid's step between two of
    its rows or columns (a corridor 0.6 m wide leaves a band 0.16 m wide for the nodes, the grid's step is 0.4 m)
    then has nodes along it, not only where a robot's own path runs (a dead end two robots swap places in, with
    a bay away from their paths, had none: "no order of moves exists")."""
    off = grid[~_node_ok(model, grid)] if len(grid) <= MAX_SNAPPED else np.zeros((0, 2))
    if not len(off):
        return np.zeros((0, 2))
    k = np.arange(-SNAP_STEPS, SNAP_STEPS + 1) * (SPACING / SNAP_STEPS)
    shifts = np.array([(dx, dy) for dy in k for dx in k if dx or dy])
    cand = (off[:, None, :] + shifts[None]).reshape(-1, 2)
    ok = _node_ok(model, cand)
    box = model.box
    wall = np.min(np.column_stack([cand[:, 0] - box[0], box[2] - cand[:, 0], cand[:, 1] - box[1],
                                   box[3] - cand[:, 1]]), axis=1)
    room = np.where(ok, np.minimum(model.clearance_bound(cand, 1.0), wall), -np.inf).reshape(len(off), len(shifts))
    best = np.argmax(room, axis=1)
    found = np.isfinite(room[np.arange(len(off)), best])
    return cand.reshape(len(off), len(shifts), 2)[np.flatnonzero(found), best[found]]


def _lanes(model: SafeModel, paths: Sequence[np.ndarray], lanes: Sequence[float]) -> list:
    """The lane points beside ``paths`` ((K, 2) [m] each) as (points (M, 2) [m], the spacing [m] they keep from the
    nodes before them): at each of :func:`_beside`'s points, the first offset of ``lanes`` [m] (widest first) whose
    point may be a node. Points of the widest offset keep ``SPACING``; those of a narrower one (in a corridor too
    narrow for the widest, where two robots pass but do not stop abreast) keep a hair less than that offset, or
    the path's own points, nearer than ``SPACING``, would drop them."""
    out = []
    for p in paths:
        if not len(p) or not len(lanes):
            continue
        left = np.ones(len(_beside(p, SPACING, lanes[0])), dtype=bool)
        for k, offset in enumerate(lanes):
            pts = _beside(p, SPACING, offset)
            ok = left & _node_ok(model, pts)
            if ok.any():
                out.append((pts[ok], SPACING if k == 0 else min(SPACING, offset * (1.0 - 1e-6))))
            left &= ~ok
    return out


def roadmap(model: SafeModel, starts: np.ndarray, goals: np.ndarray, paths: Sequence[np.ndarray],
            extra: Sequence = (), lanes: Sequence[float] = ()) -> Roadmap:
    """The roadmap of ``model``'s free space (robot centres): the ``starts`` and ``goals`` (R, 2) [m] first, then
    ``extra`` points (bays), points every ``SPACING`` along each robot's solo path ``paths[i]`` ((K, 2) [m]), the
    same points shifted to either side of the path by the first offset of ``lanes`` [m] that is free there (where
    two robots may pass abreast: :func:`lane_offsets`, :func:`_lanes`), and a grid of step 2 ``SPACING`` (its points off the free space moved into it,
    :func:`_snapped`), each with ``SLACK`` to spare and kept only ``SPACING`` from those before it (starts and goals
    closer than 1 mm are one node); edges between nodes within ``LINK`` x ``SPACING`` whose segment is free."""
    starts, goals = np.asarray(starts, dtype=float), np.asarray(goals, dtype=float)
    box = model.box
    gx = np.arange(box[0], box[2] + 1e-9, 2.0 * SPACING)
    gy = np.arange(box[1], box[3] + 1e-9, 2.0 * SPACING)
    grid = np.array([(x, y) for y in gy for x in gx]).reshape(-1, 2)
    along = [(_spread(model, p, SPACING), SPACING) for p in paths if len(p)] + _lanes(model, paths, lanes)
    candidates = []  # (points, the spacing they keep from the nodes before them)
    for cand, spacing in [(np.asarray(extra, dtype=float).reshape(-1, 2), SPACING)] + along + \
            [(grid, SPACING), (_snapped(model, grid), SPACING)]:
        if len(cand):
            candidates.append((cand[_node_ok(model, cand)], spacing))
    kept: list = []
    starts_idx, goals_idx = [], []
    for p in list(starts) + list(goals):
        for k, q in enumerate(kept):
            if math.dist(p, q) < 1e-3:
                break
        else:
            k = len(kept)
            kept.append(np.asarray(p, dtype=float))
        (starts_idx if len(starts_idx) < len(starts) else goals_idx).append(k)
    pts = np.vstack(kept)
    for cand, spacing in candidates:
        for p in cand:
            if np.hypot(*(pts - p).T).min() >= spacing:
                pts = np.vstack([pts, p])
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    u, v = np.nonzero(np.triu(d <= LINK * SPACING, k=1))
    free = model.segments_free(pts[u], pts[v]) if len(u) else np.zeros(0, dtype=bool)
    edges = np.column_stack([u[free], v[free]]).astype(int)
    return Roadmap(nodes=pts, edges=edges, starts=tuple(starts_idx), goals=tuple(goals_idx))


def lane_offsets(distance: float, reach: float) -> tuple:
    """[m] how far beside a path :func:`roadmap`'s lanes run, widest first: half ``reach`` and 1 mm, so that robots
    stopped on the two lanes are ``reach`` apart; where that is not free, half ``distance`` and 1 mm, so that a
    robot passes another standing on the other lane (overtaking in a corridor 0.80 m wide, for robots of radius
    0.15 m and clearance 0.05 m; lanes 0.201 m off its middle need 0.84 m). A corridor narrower still has none."""
    return 0.5 * reach + 1e-3, 0.5 * distance + 1e-3


class _Search:
    """The configuration search on one roadmap (see :func:`solve`)."""

    _last: "Optional[_Search]" = None

    @classmethod
    def shared(cls, rm: Roadmap, distance: float, reach: float) -> "_Search":
        """The search of ``rm`` made last, or a new one (its tables are built once per roadmap)."""
        got = cls._last
        if got is None or got.rm is not rm or got.distance != distance or got.reach != reach:
            got = cls._last = cls(rm, distance, reach)
        return got

    def __init__(self, rm: Roadmap, distance: float, reach: float):
        self.rm = rm
        n = len(rm.nodes)
        self.n = n
        p = rm.nodes
        self.d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])  # (N, N) [m]
        u, v = rm.edges[:, 0], rm.edges[:, 1]
        self.u, self.v = u, v
        self.w = self.d[u, v]
        self.graph = csr_matrix((self.w, (u, v)), shape=(n, n))
        # per node: (neighbour, edge length [m], edge index), for the search's own Dijkstra (:meth:`distances`)
        self.adj: list = [[] for _ in range(n)]
        for e, (a, b, w) in enumerate(zip(u.tolist(), v.tolist(), self.w.tolist())):
            self.adj[a].append((b, w, e))
            self.adj[b].append((a, w, e))
        self.distance, self.reach = distance, reach
        self.near = self.d < distance  # (N, N): a robot at one node is in the way of one at the other
        # (N, E): a robot at node w is in the way of a robot driving along edge e
        self.edge_near = point_segment_distance(p[:, None, :], p[u][None], p[v][None]) < distance
        goals = list(rm.goals)
        self.to_goal, self.pred = dijkstra(self.graph, directed=False, indices=goals, return_predecessors=True)
        # (R, N, N): the nodes near robot j's way from node m to its goal (along the roadmap, robots ignored)
        self.way_near = np.zeros((len(goals), n, n), dtype=bool)
        for j in range(len(goals)):
            for m in range(n):
                k, seen = m, 0
                mask = self.way_near[j, m]
                while k >= 0 and seen <= n:
                    mask |= self.near[k]
                    k = int(self.pred[j, k])
                    seen += 1

    def _open_edges(self, config: tuple, i: int) -> np.ndarray:
        """(E,) bool: the edges robot ``i`` may drive along in ``config`` (the others standing still): clear of
        them by ``distance``, between nodes that are too."""
        others = [config[j] for j in range(len(config)) if j != i]
        blocked_node = self.near[others].any(axis=0) if others else np.zeros(self.n, dtype=bool)
        blocked_node[config[i]] = False
        ok = ~(self.edge_near[others].any(axis=0) if others else np.zeros(len(self.u), dtype=bool))
        ok &= ~blocked_node[self.u] & ~blocked_node[self.v]
        return ok

    def reachable(self, config: tuple, i: int) -> tuple:
        """(distances (N,) [m], predecessors (N,)) of robot ``i``'s moves in ``config``: the others stand still."""
        ok = self._open_edges(config, i)
        g = csr_matrix((self.w[ok], (self.u[ok], self.v[ok])), shape=(self.n, self.n))
        dist, pred = dijkstra(g, directed=False, indices=config[i], return_predecessors=True)
        return dist, pred

    def distances(self, config: tuple, i: int) -> np.ndarray:
        """The distances (N,) [m] of :meth:`reachable`, without its predecessors: a plain Dijkstra over the node
        lists (the roadmaps are small; building a sparse matrix per call cost ten times more). The same values:
        each is the least of ``dist[u] + w`` over the edges into the node, added in the same order."""
        ok = self._open_edges(config, i).tolist()
        dist = [math.inf] * self.n
        src = config[i]
        dist[src] = 0.0
        heap = [(0.0, src)]
        adj = self.adj
        while heap:
            d, a = heapq.heappop(heap)
            if d > dist[a]:
                continue
            for b, w, e in adj[a]:
                if ok[e]:
                    nd = d + w
                    if nd < dist[b]:
                        dist[b] = nd
                        heapq.heappush(heap, (nd, b))
        return np.array(dist)

    def stops(self, config: tuple, i: int, dist: np.ndarray) -> list:
        """Robot ``i``'s candidate stops in ``config`` (node indices): its goal, the node nearest its goal, then up
        to ``STOPS`` others, those in the fewest other robots' ways first, nearer first, each ``2 reach`` from the
        stops before it."""
        others = [config[j] for j in range(len(config)) if j != i]
        ok = np.isfinite(dist)
        ok[config[i]] = False
        if others:
            gap = self.d[others].min(axis=0)
            goal = self.rm.goals[i]
            ok &= (gap >= self.reach) | ((np.arange(self.n) == goal) & (gap >= self.distance))
        cand = np.flatnonzero(ok)
        if not len(cand):
            return []
        out = []
        goal = self.rm.goals[i]
        if ok[goal]:
            out.append(int(goal))
        best = int(cand[np.argmin(self.to_goal[i, cand])])
        if best not in out:
            out.append(best)
        ways = sum(self.way_near[j, config[j]][cand].astype(int) for j in range(len(config)) if j != i) \
            if others else np.zeros(len(cand), dtype=int)
        ranked = cand[np.lexsort((dist[cand], ways))]
        # the first in that order each time that is 2 reach from every stop chosen before it (and not one of ``out``)
        left = ~np.isin(ranked, out)
        chosen: list = []
        while len(chosen) < STOPS and left.any():
            c = int(ranked[np.argmax(left)])
            chosen.append(c)
            left &= self.d[c, ranked] >= 2.0 * self.reach
        return out + chosen

    def h(self, config: tuple) -> float:
        """Every robot's roadmap distance to its goal [m], plus ``BLOCKING`` for each robot standing in another's
        way to its goal."""
        c = list(config)
        robots = np.arange(len(c))
        ways = int(self.way_near[robots, c][:, c].sum()) - len(c)  # (each way holds its robot)
        return float(self.to_goal[robots, c].sum()) + BLOCKING * ways


def _path_to(pred: np.ndarray, start: int, stop: int) -> tuple:
    out = [stop]
    while out[-1] != start:
        out.append(int(pred[out[-1]]))
    return tuple(reversed(out))


def expansion_limit(robots: int) -> int:
    """Configurations a search of ``robots`` robots expands at most: :data:`MAX_EXPANSIONS`, more for a fleet so small
    that :data:`MAX_CONFIGURATIONS` allows it (4 robots: 10 000; two pairs that swap the ends of a corridor crossed by
    another, each pair in file, needed about 7000)."""
    return max(MAX_EXPANSIONS, MAX_CONFIGURATIONS // ((STOPS + 2) * max(int(robots), 1)))


def solve(rm: Roadmap, distance: float, reach: float, limit: Optional[int] = None,
          deadline: Optional[float] = None) -> "list | str":
    """The moves (:class:`Move`, in order) that take every robot from its start node to its goal node, one robot
    at a time, each keeping ``distance`` [m] from the others on its way and stopping ``reach`` [m] from them; a
    reason (str) when none is found within ``limit`` configurations expanded (default :func:`expansion_limit`), by
    ``deadline`` (a ``time.perf_counter()`` value) or at all (then none exists on this roadmap), or a goal is not
    on the start's part of the roadmap. Consecutive moves of one robot are one move."""
    if limit is None:
        limit = expansion_limit(len(rm.starts))
    search = _Search.shared(rm, distance, reach)
    start, goal = tuple(rm.starts), tuple(rm.goals)
    if not np.all(np.isfinite(search.to_goal[np.arange(len(start)), list(start)])):
        return "a robot's goal is not linked to its start on the roadmap"
    came: dict = {start: None}  # configuration -> (the one before, the robot that moved)
    g_cost = {start: 0.0}
    heap = [(WEIGHT * search.h(start), 0.0, 0, start)]
    tick = 1
    expanded = 0
    while heap:
        _f, g, _t, config = heapq.heappop(heap)
        if config == goal:
            return _moves(search, came, config)
        if g > g_cost.get(config, math.inf) + 1e-12:
            continue
        expanded += 1
        if expanded > limit:
            return f"no order of moves found within {limit} configurations"
        if deadline is not None and expanded % 16 == 0 and time.perf_counter() > deadline:
            return f"no order of moves found in the time given ({expanded} configurations)"
        last = came[config][1] if came[config] is not None else -1
        for i in range(len(config)):
            if i == last:  # (its moves are one: it went as far as it goes from there)
                continue
            dist = search.distances(config, i)
            for stop in search.stops(config, i, dist):
                nxt = config[:i] + (stop,) + config[i + 1:]
                cost = g + float(dist[stop]) + MOVE_COST
                if cost < g_cost.get(nxt, math.inf) - 1e-12:
                    g_cost[nxt] = cost
                    came[nxt] = (config, i)
                    heapq.heappush(heap, (cost + WEIGHT * search.h(nxt), cost, tick, nxt))
                    tick += 1
    return NONE_EXISTS


def _moves(search: "_Search", came: dict, config: tuple) -> list:
    """The moves that lead to ``config`` in ``came``, each robot's path the shortest in its configuration."""
    chain = []
    while came[config] is not None:
        before, i = came[config]
        chain.append((before, i, config[i]))
        config = before
    out = []
    for before, i, stop in reversed(chain):
        _dist, pred = search.reachable(before, i)
        out.append(Move(i, _path_to(pred, before[i], stop)))
    return out


def replay(rm: Roadmap, moves: Sequence[Move], distance: float, reach: float) -> Optional[list]:
    """``moves`` made again from the start nodes, each robot's path found afresh (the shortest in that
    configuration) to the same stop; None when one of them can no longer be made (its stop unreachable, or within
    ``reach`` [m] of another robot, ``distance`` at the robot's goal)."""
    search = _Search.shared(rm, distance, reach)
    config = list(rm.starts)
    out = []
    for m in moves:
        stop = m.path[-1]
        if stop == config[m.robot]:
            continue
        dist, pred = search.reachable(tuple(config), m.robot)
        gap = min((search.d[stop, config[j]] for j in range(len(config)) if j != m.robot), default=math.inf)
        if not np.isfinite(dist[stop]) or gap < (distance if stop == rm.goals[m.robot] else reach):
            return None
        out.append(Move(m.robot, _path_to(pred, config[m.robot], stop)))
        config[m.robot] = stop
    return out if tuple(config) == tuple(rm.goals) else None


def simplify(rm: Roadmap, moves: Sequence[Move], distance: float, reach: float) -> list:
    """``moves`` with the stops a robot need not make left out: a robot's move is dropped (it waits where it was
    until its next move, which starts from there) whenever the sequence can still be made (:func:`replay`), the
    first moves first, until none can be dropped; then consecutive moves of one robot are one."""
    moves = list(moves)
    changed = True
    while changed:
        changed = False
        for k, m in enumerate(moves):
            if m.path[-1] == rm.goals[m.robot] and not any(n.robot == m.robot for n in moves[k + 1:]):
                continue  # (its last move, to its goal)
            got = replay(rm, moves[:k] + moves[k + 1:], distance, reach)
            if got is not None:
                moves, changed = got, True
                break
    out: list = []
    for m in moves:
        if out and out[-1].robot == m.robot:
            out[-1] = Move(m.robot, out[-1].path + m.path[1:])
        else:
            out.append(m)
    return out
