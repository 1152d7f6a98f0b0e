"""Large neighbourhood search on a whole fleet plan: re-place a few robots at a time, keep what is better.

After prioritised planning has placed every robot, the plan is improved as in MAPF-LNS (Li et al.,
"Anytime Multi-Agent Path Finding via Large Neighborhood Search", IJCAI 2021): each round takes a
small neighbourhood of robots, removes their motions, places them again one by one (the first of
them first) against every other robot's motion (kept fixed) and the ones already placed again, and
keeps the new plan only when it is better (:func:`better`: neither the makespan nor the sum of
arrivals grows, and one of them shrinks). Two rules choose the neighbourhood, in turn:

* **the longest waiter** (the sum of arrivals): the robot that arrives latest after its solo
  duration, with the robots its first-choice path at its solo timing runs into (those it waited for)
  and then the robots that pass nearest to it (up to ``size`` robots in all); it is placed again
  first, the others after it in the priority order the plan was made in;
* **the last to arrive** (the makespan), every other round while it arrives later than it would
  alone: its neighbours chosen the same way, it moves up among them one place at a time (the least
  change first) until a try shortens the makespan.

A robot whose neighbourhood did not improve the plan is tried once more with its neighbours in a
random order (a generator seeded with ``seed``), then left out (``tries``) until some round improves
the plan; the search stops after ``rounds`` rounds, or ``patience`` rounds in a row without
improvement, or when no robot is left. So the result depends on the plan, the seed and these counts
only, never on wall time (but that a fleet plan past its ``coordination_time_limit`` stops searching, and keeps
the plan in hand). A try stops as soon as it can no longer beat the plan in hand (the robots
not yet placed again counted at their solo durations). A robot placed again among the very robots a
remembered placement of it was planned against (or robots that never come near it) gets that
placement back (:meth:`.coordination.Coordinator._reuse`: the same motion as placing it afresh).
Every kept plan passes the exact separation check (:func:`separated`: every robot placed again
against every other robot, exact between samples).

Plain numpy in, plain numpy out: no ROS. Times in samples of T, lengths in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time
from typing import Optional, Sequence

import numpy as np

from mrnav_planner.fleet import speculative
from mrnav_planner.fleet.coordination import Coordinator, Placed, clear_of, first_conflict


@dataclass(frozen=True)
class Result:
    """What :func:`improve` did: the plan (``placed`` per robot index), ``rounds`` run, ``kept`` (rounds that
    improved the plan) and the fleet costs (makespan, sum of arrivals) [samples] ``before`` and ``after``."""

    placed: list
    rounds: int
    kept: int
    before: tuple
    after: tuple


def fleet_cost(placed: Sequence[Placed]) -> tuple:
    """(makespan, sum of arrival times) of a fleet plan [samples]."""
    return max(len(p.xy) for p in placed) - 1, sum(len(p.xy) - 1 for p in placed)


def better(new: tuple, old: tuple) -> bool:
    """True when the fleet cost ``new`` (makespan, sum of arrivals) is better than ``old``: one of them smaller,
    the other not larger (a plan kept is never worse by either count)."""
    return new != old and new[0] <= old[0] and new[1] <= old[1]


def separated(placed: Sequence[Placed], changed: Sequence[int], distance: float) -> bool:
    """True when every robot of ``changed`` keeps ``distance`` [m] from every other robot at every instant
    (exact between samples, each parked at its end)."""
    for i in changed:
        others = [p.xy for j, p in enumerate(placed) if j != i]
        if not clear_of(placed[i].xy, others, distance):
            return False
    return True


def _closest_approach(xy: np.ndarray, others: Sequence[np.ndarray]) -> np.ndarray:
    """Smallest distance [m] (J,) between ``xy`` (K, 2) and each of ``others`` sampled at the same times
    (each parked at its last sample)."""
    h = max([len(xy)] + [len(t) for t in others])
    k = np.arange(h)
    a = xy[np.minimum(k, len(xy) - 1)]
    out = np.empty(len(others))
    for j, t in enumerate(others):
        d = a - t[np.minimum(k, len(t) - 1)]
        out[j] = float(np.sqrt((d * d).sum(1)).min())
    return out


def neighbours(coord: Coordinator, placed: Sequence[Placed], target: int, size: int,
               rng: np.random.Generator) -> list:
    """The neighbourhood of ``target``: itself first, then the robots its first-choice path at its solo
    timing runs into (in a random order), then the robots that pass nearest to its motion; ``size`` at most."""
    solo = coord.first[target].solo_xy
    rest = [j for j in range(len(placed)) if j != target]
    blockers = [j for j in rest if first_conflict(solo, [placed[j].xy], coord.cfg.distance) is not None]
    blockers = [blockers[k] for k in rng.permutation(len(blockers))]
    others = [j for j in rest if j not in blockers]
    if others:
        near = _closest_approach(placed[target].xy, [placed[j].xy for j in others])
        others = [others[k] for k in np.argsort(near, kind="stable")]
    return ([target] + blockers + others)[:max(size, 1)]


def _replace(coord: Coordinator, placed: list, group: Sequence[int], bound: tuple,
             shorter: bool = False) -> Optional[list]:
    """``placed`` with the robots of ``group`` placed again in that order against all the others; None when one
    cannot be placed or the plan can no longer beat ``bound`` (robots not yet placed counted at their solo
    duration, a lower bound of their arrival), or with ``shorter`` no longer have a smaller makespan."""
    new = list(placed)
    removed = set(group)
    fixed = [len(p.xy) - 1 for j, p in enumerate(placed) if j not in removed]
    done: list = []
    for rank, i in enumerate(group):
        floors = [coord.solo_samples(j) for j in group[rank:]]
        low = (max(fixed + done + floors), sum(fixed) + sum(done) + sum(floors))
        if not better(low, bound) or (shorter and low[0] >= bound[0]):
            return None
        ahead = {j: new[j].xy for j in range(len(new)) if j not in removed or j in group[:rank]}
        got = coord._reuse(i, ahead)  # the very motion placing it afresh would give, when it is remembered
        if got is None:
            others = list(ahead.values())
            got = coord.place(i, others, np.array([xy[-1] for xy in others]) if others else np.zeros((0, 2)))
            if not isinstance(got, Placed):
                return None
            coord._remember(i, ahead, got)
        new[i] = got
        done.append(len(got.xy) - 1)
    return new


def _setup(coord: Coordinator, placed: Sequence[Placed], failures: np.ndarray, idle: int, r: int,
           rng: np.random.Generator, size: int, tries: int, patience: int, rank: dict) -> Optional[tuple]:
    """Round ``r`` of :func:`improve` as far as it is chosen: (target robot, ``shorter``, the groups to try in
    turn), its random draws taken from ``rng``; None when the search stops before it (no draw taken then)."""
    n = len(placed)
    if patience and idle >= patience:
        return None
    arrival = np.array([len(p.xy) - 1 for p in placed])
    late = arrival - np.array([coord.solo_samples(i) for i in range(n)])
    open_ = (late > 0) & (failures < tries)
    if not open_.any():
        return None
    target, shorter = -1, False
    if r % 2 == 1:  # the last to arrive, while it could arrive earlier
        last = int(np.argmax(arrival))
        if open_[last]:
            target, shorter = last, True
    if target < 0:
        target = int(np.argmax(np.where(open_, late, -1)))
    group = neighbours(coord, placed, target, size, rng)
    if failures[target]:  # a later try around the same robot: the neighbours in a random order
        tries_ = [[target] + [group[1:][k] for k in rng.permutation(len(group) - 1)]]
    else:  # in the priority order the plan was made in
        tries_ = [[target] + sorted(group[1:], key=rank.__getitem__)]
    if shorter and not failures[target]:
        # the last to arrive moves up among its neighbours one place at a time (the least change first),
        # until the makespan shrinks
        ahead = sorted(group[1:], key=rank.__getitem__)
        up = sum(rank[j] < rank[target] for j in ahead)
        tries_ = [ahead[:p] + [target] + ahead[p:] for p in range(up - 1, -1, -1)] or tries_
    return target, shorter, tries_


def _attempt(coord: Coordinator, placed: list, groups: Sequence[Sequence[int]], cost: tuple,
             shorter: bool) -> Optional[list]:
    """The plan of the first of ``groups`` whose robots, placed again, beat ``cost`` and keep apart; None if none."""
    for group in groups:
        new = _replace(coord, placed, group, cost, shorter)
        if new is not None and better(fleet_cost(new), cost) and separated(new, group, coord.cfg.distance):
            return new
    return None


def _chain(coord: Coordinator, placed: list, chosen: Sequence[tuple], cost: tuple) -> list:
    """:func:`_attempt` of each round of ``chosen`` [(target, shorter, groups)] in turn, each as if the ones
    before it failed, up to the first that improves the plan: their answers (None for a failed round)."""
    out: list = []
    for _target, shorter, groups in chosen:
        out.append(_attempt(coord, placed, groups, cost, shorter))
        if out[-1] is not None:
            break
    return out


def improve(coord: Coordinator, placed: Sequence[Placed], rounds: int, size: int = 4, seed: int = 0,
            tries: int = 2, patience: int = 0, order: Optional[Sequence[int]] = None, workers: int = 1,
            child_wait: float = speculative.WAIT, ahead_from: float = 0.02) -> Result:
    """Up to ``rounds`` neighbourhood rounds on the fleet plan ``placed`` (see the module docstring).

    Parameters
    ----------
    coord : Coordinator
        The fleet's coordinator (its first choices, detour builder and settings place the robots again).
    placed : sequence of Placed
        A complete fleet plan that keeps the robots apart, one per robot index.
    rounds : int
        Neighbourhoods tried at most (0: the plan is returned as given).
    size : int
        Robots per neighbourhood (the chosen robot included).
    seed : int
        Seed of the random order of the neighbours.
    tries : int
        Neighbourhoods tried around one robot without improvement before it is left out (until a round
        improves the plan).
    patience : int
        Stop after this many rounds in a row that did not improve the plan (0: only after ``rounds``).
    order : sequence of int, optional
        The priority order ``placed`` was planned in: a first try around a robot places its neighbours
        in that order (after it), later tries in a random one. Default: by robot index.
    workers : int
        Processes: 1 runs every round here; more run the next ``workers - 1`` rounds ahead in forked
        children as if the rounds before them fail (see the notes below). The same result for any count.
    child_wait : float
        Longest wait [s] for a child's answer once this process's own round is done (then the child is
        killed and its round run here: slower, never different).
    ahead_from : float
        Rounds are run ahead only while the last round run here took at least this long [s] (a fork costs
        a few milliseconds; on small fleets the rounds are cheaper than that). Never changes the result.

    Returns
    -------
    Result; its plan is never worse than ``placed`` by makespan or by sum of arrivals (:func:`better`).

    Notes
    -----
    Speculative execution (``workers`` > 1, :mod:`.speculative`). A failed round changes only the failure
    counts, the rounds without improvement and the random state. So before round r runs here, rounds
    r+1 .. r+workers-1 are chosen (their targets, groups and random draws) as if every round before them
    fails, and each is tried in a child forked now. When round r fails, round r+1's answer is the child's
    (exactly what it would have been here), and so on; at the first round that improves the plan, the
    later children are killed and the random state goes back to where it was before their draws. A
    child that gives no answer has its round run here. Progress lines come from this process, in the
    serial order; the placements a child remembered come back into the coordinator's memo (valid
    either way: a remembered placement is only kept where placing afresh gives the very same motion).
    With one worker nothing is forked and every round runs here, one after the other.
    """
    placed = list(placed)
    start = cost = fleet_cost(placed)
    n = len(placed)
    rng = np.random.default_rng(seed)
    failures = np.zeros(n, dtype=int)
    rank = {i: k for k, i in enumerate(range(n) if order is None else order)}
    kept = done = idle = 0
    r, last = 0, math.inf  # last: wall time [s] of the last round run here
    while r < rounds and not coord.past_deadline():  # (past coordination_time_limit: the plan in hand is kept)
        chosen = _setup(coord, placed, failures, idle, r, rng, size, tries, patience, rank)
        if chosen is None:
            break
        # the rounds from r on as if each fails: [(round, choice, random state before its draws)], in chains
        # of rounds around one robot (they share detours and placements): this process runs the first, a
        # child each of the next workers - 1
        queue = [(r, chosen, None)]
        chains = [[0]]
        fails, idle_ = failures.copy(), idle
        stop = False
        for q in range(r + 1, rounds if last >= ahead_from and workers > 1 else r + 1):
            fails[queue[-1][1][0]] += 1
            idle_ += 1
            state = rng.bit_generator.state
            nxt = _setup(coord, placed, fails, idle_, q, rng, size, tries, patience, rank)
            if nxt is None:
                stop = True  # the search ends there unless a round before it improves the plan
                break
            if nxt[0] != queue[-1][1][0]:
                if len(chains) == workers:
                    rng.bit_generator.state = state  # (not run ahead: its draws are taken again in turn)
                    break
                chains.append([])
            chains[-1].append(len(queue))
            queue.append((q, nxt, state))
        known = speculative.coordinator_objects(coord, placed) if len(chains) > 1 else {}
        children: list = []
        try:
            for chain in chains[1:]:
                children.append(speculative.fork(
                    coord, lambda c=[queue[k][1] for k in chain], p=placed, b=cost: _chain(coord, p, c, b), known))
            improved, own = False, 0.0
            for c, chain in enumerate(chains):
                answers: list = []
                if c == 0:
                    t0 = time.monotonic()
                    answers = _chain(coord, placed, [queue[k][1] for k in chain], cost)
                    own = last = time.monotonic() - t0
                else:
                    child, children[c - 1] = children[c - 1], None
                    try:
                        answers = speculative.answer(coord, child, child_wait + 10.0 * own)
                    except speculative.Lost:  # run the rounds here: the same answers, later
                        answers = _chain(coord, placed, [queue[k][1] for k in chain], cost)
                for k, new in zip(chain, answers):
                    q, (target, _shorter, _groups), _s = queue[k]
                    done += 1
                    r = q + 1
                    if new is not None:
                        placed, cost, kept, idle = new, fleet_cost(new), kept + 1, 0
                        failures[:] = 0
                        if k + 1 < len(queue):  # the rounds after it were chosen for a plan no longer in hand
                            rng.bit_generator.state = queue[k + 1][2]
                        improved = True
                    else:
                        failures[target] += 1
                        idle += 1
                    coord._report(f"neighbourhood search: round {q + 1}/{rounds}, {kept} improved the plan")
                if improved:
                    break
        finally:
            for child in children:
                if child is not None:
                    child.drop()
        if stop and not improved:
            break
    return Result(placed=placed, rounds=done, kept=kept, before=start, after=cost)
