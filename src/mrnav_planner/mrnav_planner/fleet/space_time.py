"""The space-time fleet plan (``coordination: space_time``, the default): every robot's solo path and timing, and
where they meet, waits, slow-downs, detours and priority changes (:mod:`.coordination`).

:func:`coordinate` runs, in turn: a roundabout where many straight lines cross at one place
(:mod:`.roundabout`); prioritised planning in two priority orders (robots that must get out of the way first,
longest and shortest solo duration first among equals; the second one run ahead in a forked child,
:mod:`.speculative`); the large neighbourhood search (:mod:`.neighbourhood`); more priority orders with the
longest waiter first; lanes that keep right where robots queue head-on (:mod:`.lanes`; also where no priority
order places the fleet, as robots swapping through a doorway); last, each late robot
placed again alone against the others' final motions (:mod:`.one_by_one`). Each alternative is
kept only when it beats the plan in hand (makespan, then sum of arrivals). A fleet that cannot be placed is
placed again with searched detours, starts kept clear, then revised prioritised planning; where none places
it, a :class:`~mrnav_planner.errors.PlanningError` names the robot, the one in its way and the place.

No ROS; times in samples of T, lengths in metres.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

import numpy as np

from mrnav_sim.model.scenario import Scenario

from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError, PlanningTimeout, PlanningTooLarge
from mrnav_planner.fleet import coordination
from mrnav_planner.fleet import head_on
from mrnav_planner.fleet import lanes
from mrnav_planner.fleet import neighbourhood
from mrnav_planner.fleet import one_by_one
from mrnav_planner.fleet import roundabout
from mrnav_planner.fleet import speculative
from mrnav_planner.fleet import steady_speeds
from mrnav_planner.fleet.coordinator_setup import (TurningCoordinator, as_option, coordination_settings,
                                                   detour_builder, smoother, tuned_with_turns)
from mrnav_planner.path import parallel
from mrnav_planner.path.clearance import SafeModel


def _priority_order(first: list, distance: float, longest_first: bool = True) -> list:
    """Robots whose start lies on other robots' paths first (they must get out of the way), robots
    whose goal lies on other robots' paths last (parked there they would block them), longest solo
    duration first among equals (or shortest first: fewer robots wait for long ones, often a smaller
    sum of arrival times)."""
    from scipy.spatial import cKDTree

    trees = [cKDTree(o.solo_xy) for o in first]

    def on_paths(p, i):
        return sum(1 for j, t in enumerate(trees) if j != i and t.query(p)[0] < distance)

    key = {i: on_paths(o.solo_xy[-1], i) - on_paths(o.solo_xy[0], i) for i, o in enumerate(first)}
    sign = -1 if longest_first else 1
    return sorted(range(len(first)), key=lambda i: (key[i], sign * len(first[i].solo_xy)))


_fleet_cost = neighbourhood.fleet_cost  # (makespan, sum of arrival times) of placed robots [samples]


# a fleet plan whose sum of arrival times exceeds this many times the sum of solo durations gets more orders
_ROUNDS_ABOVE = 1.15

# where no attempt places the fleet, it is tried once more from every robot keeping right, with at most this many
# priority changes (a cheap last look before two phases or exit 3; None: not tried)
FALLBACK_REORDERS: Optional[int] = 2


def _longest_waiter_first(coord: coordination.Coordinator, placed: list, order: list, notes: list,
                          rounds: int) -> tuple:
    """Up to ``rounds`` more priority orders, each moving the robot that arrives latest after its solo
    duration to the front of the best order so far; each run stops as soon as it cannot beat the plan in
    hand, and a plan that beats it (:func:`_fleet_cost`, lexicographically) is kept. Returns the best
    (placed, order, notes); never worse than the one given. Runs only while the plan's sum of arrival
    times is above ``_ROUNDS_ABOVE`` times the sum of solo durations."""
    first = coord.first
    solo_sum = sum(coord.solo_samples(i) for i in range(len(first)))
    tried = [list(order)]
    better = 0
    for _ in range(rounds):
        if _fleet_cost(placed)[1] <= _ROUNDS_ABOVE * solo_sum:
            break
        late = max(order, key=lambda i: len(placed[i].xy) - 1 - coord.solo_samples(i))
        new = [late] + [j for j in order if j != late]
        if new in tried:  # the same plan in hand moves the same robot: nothing new to try
            break
        tried.append(new)
        try:
            got, got_order, got_notes = coord.run(new, bound=_fleet_cost(placed), reorders=2,
                                                  stage="more priority orders, the longest waiter first")
        except coordination.CoordinationError:
            continue
        if _fleet_cost(got) < _fleet_cost(placed):
            placed, order, notes, better = got, got_order, got_notes, better + 1
    if better:
        notes = list(notes) + [f"{better} more priority order(s), the robot that waited longest first, "
                               f"beat the first ones"]
    return placed, order, notes


def _two_orders(coord: coordination.Coordinator, order: list, shortest: list, cfg: PlannerConfig) -> tuple:
    """``coord.run(order)`` and, when its final order is not ``shortest``, ``coord.run(shortest, bound=...,
    reorders=2)`` bounded by the first plan's cost (stopped as soon as it cannot beat it): (placed, order,
    notes, the second run's answer or None where it stops); a failing first run raises.

    With ``cfg.search_workers`` above one the second order runs ahead in a forked child meanwhile, without
    the bound (not known yet) nor priority changes; its answer tells what the bounded run returns when
    it placed every robot in that order (:func:`.speculative.bounded_run`), otherwise the bounded run
    runs here after the first: the same answer either way.
    """
    ahead = None
    if parallel.worker_count(cfg.search_workers) > 1 and shortest != order:
        ahead = speculative.fork(coord, lambda: coord.run(shortest, reorders=0),
                                 speculative.coordinator_objects(coord, ()))
    try:
        placed, order, notes = coord.run(order, stage="the first priority order, longest solo duration first")
        other = None
        if shortest != order:
            child, ahead = ahead, None
            other = _bounded_order(coord, shortest, _fleet_cost(placed), child)
    finally:
        if ahead is not None:
            ahead.drop()
    return placed, order, notes, other


def _bounded_order(coord: coordination.Coordinator, order: list, bound: tuple,
                   child: Optional[speculative.Ahead]) -> Optional[tuple]:
    """``coord.run(order, bound=bound, reorders=2)``, None where it stops; told from ``child`` (the same order
    run ahead without a bound, see :func:`_two_orders`) where its answer can tell."""
    if child is not None:
        try:
            got = speculative.bounded_run(coord, order, speculative.answer(coord, child, speculative.WAIT), bound)
        except speculative.Lost:  # it died, raised (e.g. it needed a priority change) or took too long
            got = speculative.UNKNOWN
        if got is not speculative.UNKNOWN:
            return got
    try:
        return coord.run(order, bound=bound, reorders=2, stage="the second priority order, shortest solo duration first")
    except coordination.CoordinationError:
        return None


def _neighbourhood_search(coord: coordination.Coordinator, placed: list, order: list, notes: list,
                          cfg: PlannerConfig, seed: int) -> tuple:
    """``cfg.neighbourhood_rounds`` rounds of :func:`.neighbourhood.improve` on the fleet plan ``placed`` (made in
    the priority ``order``), seeded with the plan's ``seed``; returns the (placed, notes) it keeps."""
    if not cfg.neighbourhood_rounds:
        return placed, notes
    coord.meeting = True  # detours beside where a waiting robot would meet another one (searched plans only)
    try:
        lns = neighbourhood.improve(coord, placed, cfg.neighbourhood_rounds, cfg.neighbourhood_size, seed,
                                    patience=cfg.neighbourhood_patience, order=order,
                                    workers=parallel.worker_count(cfg.search_workers))
    finally:
        coord.meeting = False
    if not lns.kept:
        return placed, notes
    dt = coord.cfg.dt
    return lns.placed, list(notes) + [
        f"{lns.kept} of the {lns.rounds} neighbourhood rounds run"
        + (f" (of at most {cfg.neighbourhood_rounds})" if lns.rounds < cfg.neighbourhood_rounds else "")
        + f" kept (each places a few robots again; kept when neither figure grows and one shrinks): makespan "
        f"{lns.before[0] * dt:.1f} -> {lns.after[0] * dt:.1f} s, sum of arrivals {lns.before[1] * dt:.1f} -> "
        f"{lns.after[1] * dt:.1f} s"]


def _alternative(first: list, build: Callable, make: Callable, chains: dict, label: str,
                 bound: Optional[tuple] = None, reorders: Optional[int] = None):
    """Coordinate the fleet with robot i on the path through the via points ``chains[i]`` (a list of
    candidate (M, 2) chains, each with whether its legs were checked already (see :func:`.detour_builder`), first that builds wins; the others keep their first choice); the placed
    robots and notes, or None when fewer than two such paths build or the fleet cannot be placed
    (or, given ``bound`` = :func:`_fleet_cost` of a plan in hand, cannot beat it: the run stops as
    soon as the robots placed plus the solo durations of the others reach it; ``reorders`` caps its priority
    changes, default the settings' ``max_reorders``).
    ``make(options)`` returns the coordinator of the fleet with those first choices."""
    alt_first = list(first)
    for i, candidates in chains.items():
        for vias, checked in candidates:
            alt, _ = build(i, vias, np.zeros((0, 2)), True, checked)
            if alt is not None:
                alt.label = f"{label} ({alt.label})"
                alt_first[i] = alt
                break
    if sum(a is not b for a, b in zip(alt_first, first)) < 2:
        return None
    coord = make(alt_first)
    try:
        floors = [min(len(a.solo_xy), len(b.solo_xy)) - 1 for a, b in zip(first, alt_first)]
        got, _order, notes = coord.run(sorted(range(len(first)), key=lambda i: -len(alt_first[i].solo_xy)),
                                       bound=bound, floors=floors, reorders=reorders,
                                       stage=f"the fleet alternative ({label})")
    except coordination.CoordinationError:
        return None
    return got, notes


def _roundabout(first: list, build: Callable, settings: coordination.Settings, make: Callable):
    """The fleet alternative where the robots whose straight lines cross at one place pass it on the
    right, on a ring round it (:mod:`.roundabout`; wider rings when a pillar is in the way); (placed,
    notes, (hub centre (2,) [m], ring radius [m], robots crossing there)), or None without such a place or when it
    cannot be placed."""
    hub = roundabout.find_hub([np.linspace(o.solo_xy[0], o.solo_xy[-1], 200) for o in first], settings.distance,
                              min_robots=max(4, (len(first) + 1) // 2))
    if hub is None:
        return None
    radius = roundabout.ring_radius(settings.distance, len(hub.robots))
    chains = {}
    for i in hub.robots:
        rings = [roundabout.ring_vias(first[i].solo_xy[0], first[i].solo_xy[-1], hub, radius * f)
                 for f in (1.0, 1.25, 1.5, 2.0, 2.5, 3.0)]
        chains[i] = [(v, False) for v in rings if v is not None]
    got = _alternative(first, build, make, chains, _ring_label(hub.centre))
    if got is None:
        return None
    return got[0], got[1], (hub.centre, radius, len(hub.robots))


def _ring_label(centre) -> str:
    """The label of a roundabout's options (the start of it: each option's own follows)."""
    return f"roundabout round ({centre[0]:.2f}, {centre[1]:.2f})"


def _ring_note(placed: list, ring: Optional[tuple]) -> list:
    """The note of the roundabout ``ring`` ((centre (2,) [m], ring radius [m], robots crossing there) or None) as the
    final plan ``placed`` has it: how many robots still drive on the ring after the later passes (none: no note)."""
    if ring is None:
        return []
    centre, radius, crossing = ring
    on = sum(1 for p in placed if p.option.label.startswith(_ring_label(centre)))
    if not on:
        return []
    return [f"{on} of the {crossing} robots whose straight lines cross at ({centre[0]:.2f}, {centre[1]:.2f}) pass it "
            f"on the right, on a ring of radius {radius:.2f} m or wider (a roundabout), instead of queueing through it"]


def _lanes_bound(mine: tuple, unsearched: Optional[tuple]) -> tuple:
    """The bound (makespan, sum of arrivals) [samples] of the lanes' run (:func:`_keep_right`), on which the queue is
    judged too, for the plan in hand of cost ``mine``: the cost ``unsearched`` of the plan the neighbourhood search
    started from where the plan in hand is the searched one (else None), otherwise ``mine``.

    A bound stops a run as soon as an order cannot beat it, before the priority changes that make the lanes pay (a
    queue's order turned round); the search's few seconds of gain would stop lanes that beat the searched plan by far
    (a room of 25 robots: 1756 -> 1522 s of arrivals in all). The lanes are kept only where they beat ``mine``."""
    return mine if unsearched is None else max(mine, tuple(unsearched))


def _keep_right(first: list, build: Callable, settings: coordination.Settings, make: Callable,
                bound: Optional[tuple] = None, reorders: Optional[int] = None):
    """The fleet alternative where every robot keeps right of its own path by half the required
    distance (:mod:`.lanes`), so robots meeting head-on pass; (placed, notes) or None (also when it
    cannot beat ``bound`` or needs more than ``reorders`` priority changes, see :func:`_alternative`)."""
    offset = lanes.lane_offset(settings.distance)
    chains = {}
    model = getattr(build, "model", None)
    for i, o in enumerate(first):  # narrower lanes where walls are close (down to 8 mm to spare)
        tries = [lanes.right_lane(o.solo_xy, lanes.lane_offset(settings.distance, m), taper=2.0 * settings.distance)
                 for m in (0.05, 0.02, 0.008)]
        chains[i] = [(v, False) for v in tries if v is not None]
        if model is not None:  # else a lane that narrows where the walls come close (see lanes.clipped_lane)
            clipped = lanes.clipped_lane(o.solo_xy, offset, 2.0 * settings.distance, model.points_free,
                                         model.segments_free)
            if clipped is not None:
                chains[i].append((clipped, True))
    got = _alternative(first, build, make, chains, f"keeps {offset:.2f} m right", bound, reorders)
    if got is None:
        return None
    return got[0], got[1] + [f"robots keep {offset:.2f} m right of their paths where the walls allow, to pass "
                             f"robots they meet head-on"]


def attempt(scn: Scenario, cfg: PlannerConfig, first: list, settings: coordination.Settings, build: Callable,
            smooth: Callable, seed: int, progress: Optional[Callable[[str], None]], kept_right: bool = False) -> tuple:
    """The fleet plan (placed robots, notes) of the first choices ``first`` with ``settings``: the roundabout, the
    priority orders, the neighbourhood search, the lanes, the last pass (see :mod:`.coordination`); raises
    :class:`.coordination.CoordinationError` when the fleet cannot be placed. With ``kept_right`` (the attempt after
    the others failed) the fleet starts from every robot keeping right (:func:`_keep_right`, at most
    :data:`FALLBACK_REORDERS` priority changes): robots swapping places through a doorway pass each other there."""
    make = _coordinators(scn, cfg, settings, build, smooth, progress)
    if kept_right:
        return _kept_right_attempt(cfg, first, settings, build, make, seed)
    coord = make(first)
    order = _priority_order(first, settings.distance)
    searched = None  # the plan the neighbourhood search returned (see _neighbourhood_search)
    # robots crossing at one place: the roundabout first; kept at once within 1.3 x the longest solo duration
    ring = _roundabout(first, build, settings, make)
    hub = None if ring is None else ring[2]  # its note is made from the final plan (later passes may leave the ring)
    solo_end = max(len(o.solo_xy) for o in first) - 1
    unsearched = None  # the cost of the plan the neighbourhood search started from (the lanes' bound, see below)
    if ring is not None and _fleet_cost(ring[0])[0] <= 1.3 * solo_end:
        placed, notes = ring[:2]
    else:
        # and the other way round (shortest solo duration first), kept when it beats the first order
        shortest = _priority_order(first, settings.distance, longest_first=False)
        try:
            placed, order, notes, other = _two_orders(coord, order, shortest, cfg)
        except coordination.CoordinationError:
            if ring is None:
                raise
            placed, notes = ring[:2]
        else:
            if shortest != order:
                if other is not None and _fleet_cost(other[0]) < _fleet_cost(placed):
                    placed, order, notes = other[0], other[1], other[2] + [
                        "priority to robots with shorter solo durations (fewer waits than longest first)"]
            if ring is not None and _fleet_cost(ring[0]) < _fleet_cost(placed):
                placed, notes = ring[:2]
            else:
                unsearched = _fleet_cost(placed)
                placed, notes = _neighbourhood_search(coord, placed, order, notes, cfg, seed)
                searched = placed
                placed, order, notes = _longest_waiter_first(coord, placed, order, notes, cfg.order_rounds)
        # robots queue, or one passes another in a lane of its own: try lanes for every robot (head-on meetings);
        # after a lane, kept only when neither the makespan nor the sum of arrivals grows
        mine = _fleet_cost(placed)
        bound = _lanes_bound(mine, unsearched if placed is searched else None)
        queue = bound[0] > 1.3 * solo_end
        if queue or any(p.option.lane for p in placed):
            lane = _keep_right(first, build, settings, make, bound=bound)
            got = _fleet_cost(lane[0]) if lane is not None else None
            if got is not None and got < mine and (queue or got[1] <= mine[1]):
                placed, notes = lane
    if placed is not searched:  # (again) on the plan that beat the searched one
        placed, notes = _neighbourhood_search(coord, placed, order, notes, cfg, seed)
    placed, notes = _finish(coord, placed, notes, cfg)
    return placed, list(notes) + _ring_note(placed, hub)


def _coordinators(scn: Scenario, cfg: PlannerConfig, settings: coordination.Settings, build: Callable,
                  smooth: Callable, progress: Optional[Callable[[str], None]]) -> Callable:
    """``make(options)``: the coordinator of the fleet with the first choices ``options``; every fleet alternative's
    gives tuned motions their turns back (:class:`.TurningCoordinator`)."""

    def make(options):
        return TurningCoordinator(options, build, settings, progress,
                                   lambda i, xy, yaw: tuned_with_turns(scn, cfg, i, xy, yaw), smooth)
    return make


def _kept_right_attempt(cfg: PlannerConfig, first: list, settings: coordination.Settings, build: Callable,
                        make: Callable, seed: int) -> tuple:
    """:func:`attempt` from every robot keeping right of its first choice (see there; ``make`` as
    :func:`_coordinators`'); raises :class:`.coordination.CoordinationError` where that cannot be placed either."""
    got = _keep_right(first, build, settings, make, reorders=FALLBACK_REORDERS)
    if got is None:
        raise coordination.CoordinationError(0, -1, tuple(first[0].solo_xy[0]), "keeping right does not place it")
    coord = make(first)
    placed, notes = _neighbourhood_search(coord, got[0], _priority_order(first, settings.distance), got[1], cfg, seed)
    return _finish(coord, placed, notes, cfg)


def _finish(coord: coordination.Coordinator, placed: list, notes: list, cfg: PlannerConfig) -> tuple:
    """The fleet plan ``placed`` after the last pass (:func:`_one_by_one`) and its slowed robots re-timed against the
    others' final motions, speeds held steady (:func:`.steady_speeds.improve`, ``cfg.retime_sweeps`` sweeps, looking
    ``cfg.steady_window`` [s] ahead); returns (placed, notes)."""
    placed, notes = _one_by_one(coord, placed, notes, cfg)
    if not cfg.retime_sweeps:
        return placed, notes
    dt = coord.cfg.dt
    got = steady_speeds.improve(coord, placed, int(round(cfg.steady_window / dt)), cfg.retime_sweeps)
    if not got.kept:
        return placed, notes
    changed = "".join(f"; {what} {a * dt:.1f} -> {b * dt:.1f} s" for what, a, b in
                      zip(("makespan", "sum of arrivals"), got.before, got.after) if a != b)
    return got.placed, list(notes) + [
        f"{got.kept} of {got.tried} re-timings of slowed robots against the others' final motions (the latest first) "
        f"kept, {got.earlier} arriving earlier (speeds read back steady): the fleet's speed changes "
        f"{got.variation_before:.1f} -> {got.variation_after:.1f} m/s in all{changed}"]


def _one_by_one(coord: coordination.Coordinator, placed: list, notes: list, cfg: PlannerConfig) -> tuple:
    """The last pass (:func:`.one_by_one.improve`, ``cfg.one_by_one_rounds`` placements per robot) on the fleet plan
    ``placed``; returns the (placed, notes) it keeps."""
    if not cfg.one_by_one_rounds:
        return placed, notes
    got = one_by_one.improve(coord, placed, cfg.one_by_one_rounds, cfg.search_late)
    if not got.kept:
        return placed, notes
    dt = coord.cfg.dt
    return got.placed, list(notes) + [
        f"{got.kept} of {got.placements} late robots placed again alone against the others' final motions (the latest "
        f"first) kept (neither figure grows, one shrinks): makespan {got.before[0] * dt:.1f} -> {got.after[0] * dt:.1f} s, sum of arrivals "
        f"{got.before[1] * dt:.1f} -> {got.after[1] * dt:.1f} s"]


def _if_too_large(scn: Scenario, exc: coordination.CoordinationError) -> None:
    """Raise :class:`PlanningTooLarge` naming the robot where ``exc`` is a :class:`.coordination.CoordinationTooLarge`
    (no further attempt could do with less memory)."""
    if isinstance(exc, coordination.CoordinationTooLarge):
        raise PlanningTooLarge(scn.robots[exc.robot].name, exc.reason, exc.place) from None


def coordinate(scn: Scenario, cfg: PlannerConfig, model: SafeModel, singles: list, seed: int,
               progress: Optional[Callable[[str], None]]) -> tuple:
    """Space-time coordination of the single-robot plans ``singles`` (:class:`.path.solo.Single`, scenario order):
    (placed (:class:`.coordination.Placed` per robot), notes, seconds spent) (see :mod:`.coordination`).

    A fleet that cannot be placed is placed again (with ``cfg.search_late`` > 0, after a failure that is not a timeout): with quarter-orbit detours
    searched for the robots that would arrive more than ``cfg.search_late`` late
    (:attr:`.coordination.Settings.search_late`), then also with robots keeping clear of the starts of robots
    placed after them that they would block (:attr:`.coordination.Settings.keep_starts_clear`), then with every
    robot keeping clear of the starts of all robots placed after it, with up to twice the robot count of priority
    changes (revised prioritised planning, :attr:`.coordination.Settings.avoid_later_starts`); the first that
    places it wins, the same detour cache serving all. Where none does, the first attempt's reason is raised."""
    first = [as_option(s.timed, s.waypoints, s.curve, s.clearance, "first choice") for s in singles]
    settings = coordination_settings(scn, cfg)
    if settings.time_limit > 0:  # one deadline for every run of every attempt, order and search below
        settings = dataclasses.replace(settings, deadline=time.monotonic() + settings.time_limit)
    t0 = time.perf_counter()
    build = detour_builder(scn, cfg, model)
    smooth = smoother(scn)
    late = dataclasses.replace(settings, search_late=cfg.search_late)
    again = [(late, f"with quarter-orbit detours searched for every robot more than {cfg.search_late:g} s late"),
             (dataclasses.replace(late, keep_starts_clear=True),
              f"with quarter-orbit detours searched for every robot more than {cfg.search_late:g} s late and robots "
              f"keeping clear of the starts of robots placed after them"),
             (dataclasses.replace(late, avoid_later_starts=True, max_reorders=2 * len(first)),
              "revised prioritised planning: every robot keeps clear of the starts of all robots placed after it")] \
        if cfg.search_late > 0 else []
    try:
        placed, notes = attempt(scn, cfg, first, settings, build, smooth, seed, progress)
    except coordination.CoordinationError as exc:
        _if_too_large(scn, exc)
        placed = None
        timed_out = isinstance(exc, coordination.CoordinationTimeout)
        for k, (variant, how) in enumerate(again if not timed_out else []):
            if progress is not None:  # (a further attempt, not a failure: the plan goes on)
                progress(f"attempt {k + 2} of the fleet plan (attempt 1 could not place {scn.robots[exc.robot].name}): "
                         f"{how}")
            try:
                placed, notes = attempt(scn, cfg, first, variant, build, smooth, seed, progress)
            except coordination.CoordinationTimeout:
                timed_out = True
                break
            except coordination.CoordinationTooLarge as big:
                _if_too_large(scn, big)
            except coordination.CoordinationError:
                continue
            notes = list(notes) + [f"placed on attempt {k + 2}, {how} (the first could not place "
                                   f"{scn.robots[exc.robot].name})"]
            break
        if placed is None and not timed_out and FALLBACK_REORDERS is not None:
            if progress is not None:
                progress(f"attempt {len(again) + 2} of the fleet plan (attempt 1 could not place "
                         f"{scn.robots[exc.robot].name}): every robot keeping right")
            try:
                placed, notes = attempt(scn, cfg, first, settings, build, smooth, seed, progress, True)
            except coordination.CoordinationTimeout:
                timed_out = True
            except coordination.CoordinationTooLarge as big:
                _if_too_large(scn, big)
            except coordination.CoordinationError:
                pass
            else:
                notes = list(notes) + [f"placed keeping right after {len(again) + 1} attempt(s) (the first could not "
                                       f"place {scn.robots[exc.robot].name})"]
        if placed is None:
            name = scn.robots[exc.robot].name
            x, y = exc.place
            error = PlanningTimeout if timed_out else PlanningError
            paths = {r.name: f.solo_xy for r, f in zip(scn.robots, first)}  # drawn by the plan command's figure
            if exc.blocker < 0:
                raise error(name, f"{exc.reason}; robot {name} was next, at ({x:.2f}, {y:.2f}) m", exc.place,
                            paths=paths) from None
            other = scn.robots[exc.blocker].name
            start = scn.robots[exc.robot].start
            # the commonest reasons, said in words: the two meet head-on, or must change order, where the way is
            # too narrow for two
            pair = (first[exc.robot].solo_xy, first[exc.blocker].solo_xy, model, settings.distance)
            narrow = head_on.narrow_meeting(*pair) or head_on.narrow_overtaking(*pair)
            why = exc.reason if narrow is None else f"{exc.reason}; {narrow}"
            if math.dist(exc.place, start) < settings.distance and \
                    math.dist(scn.robots[exc.blocker].goal, start) < settings.distance:
                # the place named is its own start, where the other robot parks: it could not get away in time
                raise error(name, f"cannot get away from its start ({start[0]:.2f}, {start[1]:.2f}) m, robot "
                                  f"{other}'s goal, before {other} arrives there: {why}", exc.place, other,
                            paths) from None
            raise error(name, f"cannot get past robot {other} near ({x:.2f}, {y:.2f}) m: {why}", exc.place, other,
                        paths) from None
    if settings.deadline and time.monotonic() > settings.deadline:  # the searches stopped there, keeping the plan
        notes = list(notes) + [
            "coordination_time_limit reached while the plan was being improved: the passes still to run were cut "
            "short and this plan kept, so a faster or less loaded machine (or a higher limit) may give a better one"]
    return placed, notes, time.perf_counter() - t0
