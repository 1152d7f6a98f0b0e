"""Quarter-orbit (QO) cell decomposition and search: the first, collision-free path of QOPSO.

This is a **reconstruction**. The original QO paper (ref. [16] of Kanoon et
al.) is not available to us; Section 3.1 of our reference paper only says
that QO is a cell decomposition with "quarter orbits cells instead of grid
cells and vertical lines cells", that it drives the robot toward the goal
"from orbit to orbit with obstacle avoidance", that it finds a path whenever a
collision-free one exists, and that the path is not the shortest.

Our reading
-----------
* **Orbits.** Concentric circles around the *goal* with radii
  ``r_k = k * dr`` (``dr`` = ``qo_radius_step``), ``k = 1..K`` so that the
  outermost orbit covers the whole workspace.
* **Quarter-orbit cells.** Each orbit is cut into its four quarters
  (quadrants about the goal) and each quarter into ``ceil((pi/2) r_k / dr)``
  equal arcs, so a cell is an annular sector about ``dr`` by ``dr`` whose
  node is the centre of the arc. Cells stay aligned with the quarters, so
  the cell count per quarter grows with the orbit index.
* **Free cells and moves.** A node is free when it lies outside every
  inflated obstacle (see :class:`mrnav_planner.path.clearance.SafeModel`) and
  inside the workspace shrunk by radius + clearance. A *mixed* cell, whose
  centre is blocked but part of whose sector is free, keeps a node at the
  freest of 3 x 3 points spread over the sector, so corridors narrower than
  a cell are not lost (our addition). The robot may move
  along its orbit to the neighbouring cell, or inward/outward to the cells of
  the next orbit whose arcs overlap its own (and their immediate
  neighbours). A move is allowed only when the straight segment between the
  two nodes is collision-free (exact test against the inflated model). The
  innermost orbit connects to the goal and the start connects to the nodes
  around it, both by collision-free segments.
* **Search.** "Drive toward the goal orbit to orbit, backing out of dead
  ends" is implemented as a best-first (Dijkstra) search over this cell
  graph with the Euclidean move length as cost. The frontier keeps every
  untried alternative, so dead ends are left automatically (that is the
  backtracking) and a path is found whenever one exists at this resolution;
  among the cell paths it returns the shortest one. When there is none the
  search is repeated with ``dr`` halved (``qo_refinements`` times) before
  the request is declared impossible.

The cell sequence, prefixed with the start and suffixed with the goal, is the
QO path (Fig. 7a). :func:`simplify` then drops the nodes that a collision-free
straight segment can skip; the remaining waypoints are what PSO optimises.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from mrnav_planner.path.clearance import SafeModel


class NoPathError(RuntimeError):
    """The quarter-orbit search found no collision-free cell path."""


@dataclass(frozen=True)
class QOResult:
    """Result of the quarter-orbit search.

    Attributes
    ----------
    path : (N, 2) array [m]
        Start, cell nodes, goal.
    radius_step : float
        Orbit step that found it [m].
    cells : int
        Number of free cells in the decomposition.
    """

    path: np.ndarray
    radius_step: float
    cells: int


@dataclass(frozen=True)
class _Template:
    """The goal-independent part of a decomposition with orbits ``1..K`` (its layout in units of ``dr``).

    ``orbit`` (M,) orbit index k, ``within`` (M,) index within the orbit, ``cos``/``sin`` (M,) of the
    node's angle about the goal, ``counts`` (K+1,) cells per orbit (index 0 unused), ``nbr`` (M, D) the
    candidate moves of :func:`_moves` by source node (the other end's index, -1 padded). Orbit-major
    order, so the decomposition with fewer orbits is a prefix of the nodes (:meth:`prefix`).
    """

    orbit: np.ndarray
    within: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    counts: np.ndarray
    nbr: np.ndarray

    @classmethod
    def build(cls, k_max: int) -> "_Template":
        ks = np.arange(1, k_max + 1)
        per_quarter = np.maximum(1, np.ceil(0.5 * math.pi * ks)).astype(int)  # r_k / dr = k
        counts = 4 * per_quarter
        orbit = np.repeat(ks, counts)
        within = np.concatenate([np.arange(c) for c in counts])
        theta = (within + 0.5) * (2.0 * math.pi / np.repeat(counts, counts))
        counts = np.concatenate([[1], counts])
        nbr = _moves(orbit, within, counts)
        return cls(orbit, within, np.cos(theta), np.sin(theta), counts, nbr)

    def prefix(self, k: int):
        """Orbit index (M,), index within orbit (M,), cos, sin (M,), counts (k+1,), moves (M, D) of orbits 1..k
        (the moves' other ends index these M nodes; -1 or >= M: no move)."""
        m = int(np.sum(self.counts[1:k + 1]))
        return self.orbit[:m], self.within[:m], self.cos[:m], self.sin[:m], self.counts[:k + 1], self.nbr[:m]


_TEMPLATE_STEP = 16  # templates are built for a multiple of this many orbits
_TEMPLATE_NODES = 1_000_000  # largest template kept (about 60 bytes a node with its moves)
_templates: list = []  # the one template kept: the largest asked for so far (a prefix serves fewer orbits)


def _template(k: int) -> _Template:
    """A template of at least ``k`` orbits: the kept one, or a new one (kept if not too large)."""
    if _templates and len(_templates[0].counts) > k:
        return _templates[0]
    k_cap = _TEMPLATE_STEP * int(math.ceil(k / _TEMPLATE_STEP))
    if math.pi * k_cap * k_cap > _TEMPLATE_NODES:  # about the node count of k_cap orbits
        return _Template.build(k)
    _templates[:] = [_Template.build(k_cap)]
    return _templates[0]


def _orbit_nodes(goal: np.ndarray, dr: float, rmax: float):
    """Node positions (M, 2), orbit index (M,), index within orbit (M,), cells per orbit (K+1,), moves (M, D).

    ``moves[i]`` holds the indices of the nodes a move from node i reaches (-1 or >= M: none); every
    move is listed once, at one of its ends. The layout comes from a cached :class:`_Template` (it
    depends on the orbit count only); a decomposition of more than ``_TEMPLATE_NODES`` nodes is built
    on its own and not kept.
    """
    k = int(math.ceil(rmax / dr))
    orbit, within, cos, sin, counts, nbr = _template(k).prefix(k)
    r = orbit * dr
    pos = goal + np.column_stack([r * cos, r * sin])
    return pos, orbit, within, counts, nbr


def _kept_edges(keep: np.ndarray, nbr: np.ndarray) -> np.ndarray:
    """The moves (E, 2) between the nodes ``keep`` (K,) (indices into ``nbr``'s rows), renumbered 0..K-1."""
    m = len(nbr)
    remap = np.full(m + 1, -1)
    remap[keep] = np.arange(len(keep))
    rows = nbr[keep]
    tgt = remap[np.where((rows >= 0) & (rows < m), rows, m)]
    ok = tgt >= 0
    src = np.broadcast_to(np.arange(len(keep))[:, None], rows.shape)
    return np.column_stack([src[ok], tgt[ok]])


def _moves(orbit: np.ndarray, within: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Candidate moves (M, D) by source node (-1: none): along each orbit to the next cell, and outward
    to the cells of the next orbit whose arcs overlap this cell's and their immediate neighbours."""
    first = np.concatenate([[0], np.cumsum(counts[1:])])  # first node index of orbit k (k >= 1)
    idx = np.arange(len(orbit))
    k = orbit
    n_k = counts[k]
    has_next = k < len(counts) - 1
    src = idx[has_next]
    kk = k[has_next]
    n_in = counts[kk]
    n_out = counts[kk + 1]
    lo = np.floor(within[has_next] * n_out / n_in).astype(int) - 1
    hi = np.floor(((within[has_next] + 1) * n_out - 1e-9) / n_in).astype(int) + 1
    span = int((hi - lo).max()) + 1 if len(src) else 0
    nbr = np.full((len(orbit), 1 + span), -1, dtype=np.int32)
    nbr[:, 0] = first[k - 1] + (within + 1) % n_k
    for off in range(span):
        j = lo + off
        nbr[src, 1 + off] = np.where(j <= hi, first[kk] + j % n_out, -1)
    return nbr


def _shift_blocked(model: SafeModel, goal, pos, orbit, counts, lb, dr):
    """Move the node of a cell whose centre is blocked to its freest free point, if it has one.

    A cell is "free" in our decomposition when any of 3 x 3 points spread over its annular sector
    is free (a mixed cell, partly covered by an obstacle, is still usable); its node is then the
    point with the largest clearance bound. This keeps narrow corridors that miss the cell centres.
    All blocked cells' points are bounded in one batch; a node left blocked is never used.
    """
    blocked = np.flatnonzero(lb < -1e-9)
    # a centre deeper inside a polygon than a cell's extent (radial dr / 3 plus the arc of angle
    # dth / 3 at radius r + dr / 3, an upper bound on how far its 8 points lie) cannot have a free
    # point (the depth is 1-Lipschitz): those cells stay blocked, and their nodes where they are
    rel = pos[blocked] - goal
    r = np.hypot(rel[:, 0], rel[:, 1])
    dth = 2.0 * math.pi / counts[orbit[blocked]]
    reach = dr / 3.0 + (r + dr / 3.0) * dth / 3.0
    keep = lb[blocked] >= -(reach + 1e-6)
    blocked, rel, r, dth = blocked[keep], rel[keep], r[keep], dth[keep]
    if not len(blocked):
        return pos, lb
    th = np.arctan2(rel[:, 1], rel[:, 0])
    offsets = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if a or b]
    rr = r[None] + np.array([a for a, _ in offsets], dtype=float)[:, None] * dr / 3.0  # (8, B)
    tt = th[None] + np.array([b for _, b in offsets], dtype=float)[:, None] * dth[None] / 3.0
    cand = goal + np.stack([rr * np.cos(tt), rr * np.sin(tt)], axis=-1)  # (8, B, 2)
    flat = cand.reshape(-1, 2)
    cl = np.where(model.in_box(flat), model.clearance_bound(flat, 2.0 * dr), -np.inf).reshape(len(offsets), -1)
    # the centre, then the 8 points in order; the first with the largest bound wins
    scores = np.vstack([lb[blocked][None], cl])
    pick = np.argmax(scores, axis=0)
    best_lb = scores[pick, np.arange(len(blocked))]
    best_pos = np.where((pick > 0)[:, None], cand[np.maximum(pick - 1, 0), np.arange(len(blocked))], pos[blocked])
    pos = pos.copy()
    lb = lb.copy()
    pos[blocked] = best_pos
    lb[blocked] = best_lb
    return pos, lb


def _free_edges(model: SafeModel, pos: np.ndarray, clear_lb: np.ndarray, e: np.ndarray,
                chunk: int = 4000):
    """(E,) True for the candidate moves ``e`` (E, 2) whose segments are free (the exact segment test),
    and (E,) their lengths [m].

    Clearance bounds are 1-Lipschitz lower bounds, so a point at distance t from end a along a segment
    of length L keeps at least ``max(lb_a - t, lb_b - (L - t)) >= (lb_a + lb_b - L) / 2``: a segment
    with ``lb_a + lb_b >= L`` is free without the test (the test would say the same).
    """
    a = pos[e[:, 0]]
    b = pos[e[:, 1]]
    length = np.hypot(*(b - a).T)
    sure = clear_lb[e[:, 0]] + clear_lb[e[:, 1]] >= length + 1e-9
    ok = sure.copy()
    todo = np.flatnonzero(~sure)
    for s in range(0, len(todo), chunk):
        part = todo[s:s + chunk]
        ok[part] = model.segments_free(a[part], b[part])
    return ok, length


CIRCLES_GROWN = ("a circle is a polygon of planner parameter 'polygon_sides' (32 by default) sides round it, grown up to 0.5 % of "
                 "its radius + the safety distance more towards the polygon's corners, 18 mm for a circle of 3.5 m")
"""What the planner's safety distance is round a circle obstacle (its errors say it): the safe model's polygons are
circumscribed (:meth:`.clearance.SafeModel.build`), up to 1 / cos(pi / n) - 1 = 0.48 % beyond the grown radius with
n = 32 sides (a start 15 mm outside radius + clearance of a circle of 3.5 m was refused in one direction and
accepted in another, under a message that spoke of 2 mm)."""


def search(model: SafeModel, start: np.ndarray, goal: np.ndarray, radius_step: float,
           refinements: int = 1, max_cells: int = 0, straight_blocked: bool = False) -> QOResult:
    """Quarter-orbit path from ``start`` to ``goal`` (both (2,) [m]).

    The straight segment ``start``-``goal`` is returned when free; ``straight_blocked=True`` says the
    caller found ``model.segments_free(start, goal)`` False already (it is not tested again).

    With ``max_cells`` > 0, a map whose decomposition at ``radius_step`` would hold more cells
    (about ``pi r_max^2 / dr^2``) is first searched with the step enlarged until it fits, then with
    the step halved back down to ``radius_step`` only while no path is found: big maps plan in
    seconds and bounded memory, narrow passages are still found at the fine step.

    Raises
    ------
    NoPathError
        When no cell path exists at ``radius_step`` nor at any of the ``refinements`` halvings.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    for what, point in (("start", start), ("goal", goal)):  # (the scenario's check leaves out the planner's margin)
        if not model.points_free(point[None])[0]:
            raise NoPathError(f"the {what} ({point[0]:.4f}, {point[1]:.4f}) m lies within the planner's safety "
                              f"distance of an obstacle or wall (radius + clearance + its margin, planner parameter "
                              f"'margin', 2 mm by default; {CIRCLES_GROWN}): move it a few millimetres further away")
    if not straight_blocked and model.segments_free(start[None], goal[None])[0]:
        return QOResult(np.array([start, goal]), radius_step, 0)
    steps = []
    if max_cells > 0:
        box = model.box
        corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[0], box[3]], [box[2], box[3]]])
        rmax = float(np.max(np.hypot(*(corners - goal).T)))
        coarse = rmax * math.sqrt(math.pi / max_cells)
        while coarse > radius_step * 1.01:
            steps.append(coarse)
            coarse *= 0.5
    steps += [radius_step * 0.5 ** k for k in range(refinements + 1)]
    last = None
    for dr in steps:
        try:
            return _search_once(model, start, goal, dr)
        except NoPathError as exc:
            last = exc
    raise last  # type: ignore[misc]


@dataclass(frozen=True)
class _Layout:
    """What a cell graph of the same goal and step on a model with more polygons reuses (see
    :func:`_tree_with_added`): per node (K,) the position before :func:`_shift_blocked` ``pos0``
    (K, 2) [m], ``orbit``, the clearance bound before and after the shift ``lb0``, ``lb`` [m]; the
    candidate moves ``e0`` (E, 2) and which of them are free ``ok0`` (E,); ``counts`` cells per orbit.
    About 70 bytes a node: kept only for graphs of at most
    ``_LAYOUT_NODES`` nodes (a room's; a big map's graphs are built afresh, and kept small).
    """

    pos0: np.ndarray
    orbit: np.ndarray
    lb0: np.ndarray
    lb: np.ndarray
    e0: np.ndarray
    ok0: np.ndarray
    counts: np.ndarray
    _tree: list = field(default_factory=list, repr=False, compare=False)

    @property
    def tree(self) -> cKDTree:
        """k-d tree over ``pos0``, built on first use (most graphs never get discs added)."""
        if not self._tree:
            self._tree.append(cKDTree(self.pos0, balanced_tree=False, compact_nodes=False))
        return self._tree[0]


@dataclass(frozen=True)
class GoalTree:
    """The cell graph of one goal and step, solved once: every node's shortest path to the goal.

    ``pos`` (M, 2) [m] node positions, ``free`` (M,) bool, ``dist`` (M,) [m] cell-path length to the
    goal (inf: unreachable), ``pred`` (M,) next node towards the goal (``M``: the goal itself);
    ``enclosed`` is True when no innermost cell reaches the goal.
    """

    goal: np.ndarray
    dr: float
    pos: np.ndarray
    free: np.ndarray
    dist: np.ndarray
    pred: np.ndarray
    enclosed: bool
    layout: "_Layout | None" = field(default=None, repr=False, compare=False)

    def path_from(self, model: SafeModel, start: np.ndarray) -> QOResult:
        """The shortest cell path from ``start`` (2,) [m]: the same path a search from the start finds
        (a shortest path never comes back to its start, so it is the best link to a nearby node plus
        that node's path to the goal)."""
        dr = self.dr
        if self.enclosed:
            raise NoPathError(_reason(False, True, dr))
        near = np.flatnonzero(self.free & (np.hypot(*(self.pos - start).T) <= 2.0 * dr))
        near = near[model.segments_free(np.repeat(start[None], len(near), 0), self.pos[near])]
        if len(near) == 0:
            raise NoPathError(_reason(True, False, dr))
        cost = np.hypot(*(self.pos[near] - start).T) + 1e-12 + self.dist[near]
        k = int(np.argmin(cost))
        if not np.isfinite(cost[k]):
            raise NoPathError(f"the goal is not reachable from the start through free quarter-orbit cells "
                              f"(orbit step {dr:g} m): it is enclosed or no corridor is wide enough (a gap between "
                              f"obstacles, or an obstacle and a wall, needs more than 2 x (radius + clearance + margin) = "
                              f"{2.0 * model.inflation:.3f} m; {CIRCLES_GROWN})")
        chain = [int(near[k])]
        while chain[-1] != len(self.pos):
            chain.append(int(self.pred[chain[-1]]))
        path = np.vstack([start, self.pos[chain[:-1]], self.goal])
        return QOResult(path, dr, int(self.free.sum()))


_LAYOUT_NODES = 50_000  # largest cell graph that keeps its :class:`_Layout` (a 10 m room's has about 9 300 nodes)
_TREE_NODES = 4_000_000  # nodes kept in the per-model cache of goal trees (about 30 bytes each)


def cached_trees(model: SafeModel) -> dict:
    """The goal trees cached on ``model``, by (goal x, goal y, step), oldest first (add to it to share trees)."""
    return model.__dict__.setdefault("_qo_trees", {})


def prepare_layout(model: SafeModel, dr: float) -> None:
    """Build the cached cell layout that every goal of ``model``'s workspace needs at step ``dr`` [m]
    (e.g. once before worker processes fork, so each does not build its own); nothing for a layout too
    large to keep (big maps)."""
    box = model.box
    k = int(math.ceil((math.hypot(box[2] - box[0], box[3] - box[1]) + dr) / dr))
    if math.pi * k * k <= _TEMPLATE_NODES:
        _template(k)


def goal_tree(model: SafeModel, goal: np.ndarray, dr: float) -> GoalTree:
    """The :class:`GoalTree` of ``goal`` (2,) [m] at step ``dr`` [m], cached on ``model``.

    Every search towards the same goal on the same model (a robot's own path, detour legs back to
    its goal, re-planning) reuses it; the oldest trees are dropped beyond ``_TREE_NODES`` nodes.
    """
    cache = cached_trees(model)
    key = (float(goal[0]), float(goal[1]), float(dr))
    tree = cache.pop(key, None)
    if tree is None:
        tree = _build_tree(model, goal, dr)
    cache[key] = tree  # most recently used last
    while sum(len(t.pos) for t in cache.values()) > _TREE_NODES and len(cache) > 1:
        cache.pop(next(iter(cache)))
    return tree


def _build_tree(model: SafeModel, goal: np.ndarray, dr: float) -> GoalTree:
    ext = model.extension()
    if ext is not None:  # a model with added polygons (robots parked at their goals): its base's graph, amended
        base = goal_tree(ext[0], goal, dr)
        if base.layout is not None:
            return _tree_with_added(model, ext[1], base, goal, dr)
    box = model.box
    corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[0], box[3]], [box[2], box[3]]])
    rmax = float(np.max(np.hypot(*(corners - goal).T))) + dr
    pos, orbit, within, counts, nbr = _orbit_nodes(goal, dr, rmax)
    keep = np.flatnonzero(model.in_box(pos))
    pos0, orbit = pos[keep], orbit[keep]
    e0 = _kept_edges(keep, nbr)
    lb0 = model.clearance_bound(pos0, 2.0 * dr)
    pos, lb = _shift_blocked(model, goal, pos0, orbit, counts, lb0, dr)
    free = lb >= -1e-9
    ok = free[e0[:, 0]] & free[e0[:, 1]]
    sel = np.flatnonzero(ok)
    ok[sel], _ = _free_edges(model, pos, lb, e0[sel])
    layout = None
    if len(pos0) <= _LAYOUT_NODES:
        layout = _Layout(pos0, orbit.astype(np.int32), lb0, lb, e0.astype(np.int32), ok, counts)
    return _solve(model, goal, dr, pos, free, orbit, e0[ok], layout)


def _tree_with_added(model: SafeModel, added: SafeModel, base: GoalTree, goal: np.ndarray, dr: float) -> GoalTree:
    """The cell graph :func:`_build_tree` builds on ``model`` (``base``'s model plus the polygons of
    ``added``), from ``base``'s: the same nodes, moves and shortest paths, computed only where the added
    polygons can change them.

    Clearance bounds and segment tests are minima and conjunctions over polygons, so ``model``'s are
    ``base``'s combined with ``added``'s. A node whose bounding-circle distance to every added polygon
    is at least 3 dr keeps its node, freedom and shift (a shifted node's points lie within 0.7 dr of
    its centre, inside the polygon that blocks it, so their bound there stays below any added polygon's
    bounding-circle distance, >= 2 dr, the bound's reach); the other nodes are bounded and shifted
    afresh on ``model``. A move between two nodes where ``base`` has them keeps ``base``'s answer,
    and-ed with the added polygons' test (skipped where the ends' bounds prove the move free); the
    moves of nodes that moved are tested afresh on ``model``.
    """
    lay = base.layout
    if not added.polygons:
        return _solve(model, goal, dr, base.pos, base.free, lay.orbit, lay.e0[lay.ok0].astype(np.int64), None)
    # the nodes within 3 dr of an added polygon's bounding circle (a superset is as good: they are redone)
    found = lay.tree.query_ball_point(added._centres, added._radii + 3.0 * dr)
    near = np.unique(np.concatenate([np.asarray(f, dtype=np.int64) for f in found]))
    pos, lb = base.pos.copy(), lay.lb.copy()
    # lower bounds [m] of the distance from each node to the added polygons: a far node is 3 dr from a
    # bounding circle and its shift moved it less than dr
    own = np.full(len(pos), 2.0 * dr)
    is_near = np.zeros(len(pos), dtype=bool)
    is_near[near] = True
    if len(near):
        own[near] = added.clearance_bound(lay.pos0[near], 2.0 * dr)
        lb0 = np.minimum(lay.lb0[near], own[near])
        pos[near], lb[near] = _shift_blocked(model, goal, lay.pos0[near], lay.orbit[near], lay.counts, lb0, dr)
        shifted = near[np.any(pos[near] != lay.pos0[near], axis=1)]
        own[shifted] = added.clearance_bound(pos[shifted], 2.0 * dr)
    free = lb >= -1e-9
    moved = np.any(pos != base.pos, axis=1)  # nodes not where the base graph has them
    a, b = lay.e0[:, 0], lay.e0[:, 1]
    ok = free[a] & free[b]
    either = moved[a] | moved[b]
    fresh = np.flatnonzero(ok & either)
    ok &= lay.ok0 | either
    # a move between unmoved free nodes (free in the base graph too): the base's answer and the added
    # polygons' test, skipped where the ends' bounds prove it free (as :func:`_free_edges` does)
    kept = np.flatnonzero(ok & ~either)
    ka, kb = pos[a[kept]], pos[b[kept]]
    unsure = own[a[kept]] + own[b[kept]] < np.hypot(*(kb - ka).T) + 1e-9
    ok[kept[unsure]] = added.segments_free(ka[unsure], kb[unsure])
    if len(fresh):
        ok[fresh], _ = _free_edges(model, pos, lb, lay.e0[fresh])
    return _solve(model, goal, dr, pos, free, lay.orbit, lay.e0[ok].astype(np.int64), None)


def _solve(model: SafeModel, goal: np.ndarray, dr: float, pos: np.ndarray, free: np.ndarray, orbit: np.ndarray,
           e: np.ndarray, layout: "_Layout | None") -> GoalTree:
    """The :class:`GoalTree` of nodes ``pos`` (M, 2) [m] (``free`` (M,)) and free moves ``e`` (E, 2): the
    goal linked to the free innermost nodes it sees, every node's shortest path to it (Dijkstra)."""
    n = len(pos)
    length = np.hypot(*(pos[e[:, 1]] - pos[e[:, 0]]).T)
    inner = np.flatnonzero((orbit == 1) & free)
    inner = inner[model.segments_free(np.repeat(goal[None], len(inner), 0), pos[inner])]
    if len(inner) == 0:
        return GoalTree(goal, dr, pos, free, np.full(n, np.inf), np.full(n, n), True, layout)
    e = np.vstack([e, np.column_stack([np.full(len(inner), n), inner])])
    w = np.concatenate([length, np.hypot(*(goal - pos[inner]).T)]) + 1e-12
    graph = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n + 1, n + 1)).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
    return GoalTree(goal.copy(), dr, pos, free, dist[:n], pred[:n].astype(np.int32), False, layout)


def _search_once(model: SafeModel, start: np.ndarray, goal: np.ndarray, dr: float) -> QOResult:
    return goal_tree(model, goal, dr).path_from(model, start)


def _reason(no_start: bool, no_goal: bool, dr: float) -> str:
    if no_goal:
        return f"the goal is enclosed: no free quarter-orbit cell around it reaches it (orbit step {dr:g} m)"
    return f"the start is enclosed: no free quarter-orbit cell near it (orbit step {dr:g} m)"


def simplify(model: SafeModel, path: np.ndarray) -> np.ndarray:
    """Drop waypoints that a collision-free segment can skip (greedy farthest-visible shortcut)."""
    p = np.asarray(path, dtype=float)
    out = [p[0]]
    i = 0
    while i < len(p) - 1:
        cand = np.arange(i + 1, len(p))
        ok = model.segments_free(np.repeat(p[i][None], len(cand), 0), p[cand])
        j = int(cand[ok].max()) if ok.any() else i + 1
        out.append(p[j])
        i = j
    return np.asarray(out)
