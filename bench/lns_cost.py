"""What the neighbourhood search's placements cost, and how much of it a placement bounded by its try's cap could save.

Run: ``.venv/bin/python bench/lns_cost.py [--rooms 25:1 25:3 50:1 ...]``

A try of the neighbourhood search (:func:`mrnav_planner.fleet.neighbourhood._replace`) places its
robots one by one and is lost as soon as one arrives later than its *cap*: the latest arrival that
still lets the try beat the plan in hand (the try's bound less what the other robots already take or
take at least: the robots outside the neighbourhood and those placed before at their arrivals, those
still to place at their solo durations; the rule of ``_replace``'s bound check and of ``improve``'s
final one). For each seeded room of ``bench/fleet_scenes.py`` the planner runs as usual, watched from
outside (the coordinator's ``place``, ``_reuse`` and ``_tune`` wrapped on the instance during each
try), and this prints:

* the search's tries and placements (placed afresh; the others were remembered ones), with their time;
* the placements within their cap and those over it (the try is lost there), the latter split into
  the first choice's timing, the detours' timings and the rest (detour requests: building the paths,
  the conflict checks);
* every detour timing of a placement whose horizon lies beyond its cap, timed once more with the cap
  as its horizon: the difference is the most that cutting timings at the cap can save. A cut changes
  no plan only where no answer of the uncapped placement depends on arrivals beyond the cap, and
  a detour beyond it can be the best so far against which later detours are measured
  (``detour_gain``), so an exact cut saves less than that.

The plan time printed includes those second timings. The machine is shared: the load average is
printed at the start and the end; compare the parts of one run, not seconds across runs.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import fleet_scenes  # noqa: E402
from fleet_speed import parse_rooms  # noqa: E402
from mrnav_sim.model.scenario import parse_scenario  # noqa: E402
from mrnav_planner.fleet import neighbourhood  # noqa: E402
from mrnav_planner.fleet.coordination import Placed  # noqa: E402
from mrnav_planner.config import PlannerConfig  # noqa: E402
from mrnav_planner.planner import plan  # noqa: E402


def arrival_cap(bound: tuple, others: list, shorter: bool) -> int:
    """The latest arrival [samples] of one robot that keeps a try able to beat ``bound`` (makespan, sum):
    ``others`` the other robots' arrivals or lower bounds; lost beyond it (both costs grow with it)."""
    top, total = max(others, default=0), sum(others)
    cap = min(bound[0] - (1 if shorter else 0), bound[1] - total)
    if (max(top, cap), total + cap) == tuple(bound):  # the very same costs are not better
        cap -= 1
    return cap


class Watch:
    """Counts and times the placements of the neighbourhood search's tries (see the module docstring)."""

    def __init__(self):
        self.tries = self.kept = 0
        self.within = [0, 0.0]  # placements, seconds
        self.over = [0, 0.0, 0.0, 0.0]  # placements, seconds, first-choice timings [s], detour timings [s]
        self.beyond = [0, 0.0, 0.0]  # detour timings beyond the cap, seconds, seconds when timed to the cap
        self.search = 0.0

    def replace(self, real):
        def watched(coord, placed, group, bound, shorter=False):
            self.tries += 1
            fixed = [len(p.xy) - 1 for j, p in enumerate(placed) if j not in set(group)]
            done: list = []
            place, reuse, tune = coord.place, coord._reuse, coord._tune
            state = {"cap": None, "first": 0.0, "detours": 0.0, "i": -1}

            def cap_now(i):
                rank = len(done)
                floors = [coord.solo_samples(j) for j in group[rank + 1:]]
                return arrival_cap(bound, fixed + done + floors, shorter and rank < len(group) - 1)

            def w_reuse(i, ahead):
                got = reuse(i, ahead)
                if got is not None:
                    done.append(len(got.xy) - 1)
                return got

            def w_tune(option, others, limit, give_up=False):
                t0 = time.perf_counter()
                got = tune(option, others, limit, give_up)
                spent = time.perf_counter() - t0
                if option is coord.first[state["i"]]:
                    state["first"] += spent
                    return got
                state["detours"] += spent
                cap = state["cap"]
                if give_up and limit > cap:
                    t0 = time.perf_counter()
                    tune(option, others, cap, give_up)
                    self.beyond[0] += 1
                    self.beyond[1] += spent
                    self.beyond[2] += time.perf_counter() - t0
                return got

            def w_place(i, others, goals):
                state.update(cap=cap_now(i), first=0.0, detours=0.0, i=i)
                again = self.beyond[2]  # (the second timings below are not the placement's)
                t0 = time.perf_counter()
                got = place(i, others, goals)
                spent = time.perf_counter() - t0 - (self.beyond[2] - again)
                if isinstance(got, Placed) and len(got.xy) - 1 <= state["cap"]:
                    self.within[0] += 1
                    self.within[1] += spent
                else:
                    self.over[0] += 1
                    self.over[1] += spent
                    self.over[2] += state["first"]
                    self.over[3] += state["detours"]
                if isinstance(got, Placed):
                    done.append(len(got.xy) - 1)
                return got

            coord.place, coord._reuse, coord._tune = w_place, w_reuse, w_tune
            try:
                got = real(coord, placed, group, bound, shorter)
            finally:
                del coord.place, coord._reuse, coord._tune
            return got
        return watched

    def improve(self, real):
        def watched(coord, placed, *args, **kwargs):
            t0 = time.perf_counter()
            res = real(coord, placed, *args, **kwargs)
            self.search += time.perf_counter() - t0
            self.kept += res.kept
            return res
        return watched


SERIAL = PlannerConfig(search_workers=1)
"""Serial search: the watch wraps this process's functions, so the rounds must all run here."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rooms", nargs="*", default=["25:1", "25:3", "50:1"], metavar="N:SEED",
                    help="rooms of bench/fleet_scenes.py: N robots, seed SEED (default 25:1 25:3 50:1)")
    args = ap.parse_args(argv)
    rooms = parse_rooms(args.rooms)
    if rooms is None:
        return 2
    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores, shared)", flush=True)
    real_replace, real_improve = neighbourhood._replace, neighbourhood.improve
    for n, seed in rooms:
        watch = Watch()
        neighbourhood._replace, neighbourhood.improve = watch.replace(real_replace), watch.improve(real_improve)
        try:
            scn = parse_scenario(fleet_scenes.room(n, 5 + (seed * 5) % 11, seed))
            t0 = time.perf_counter()
            plan(scn, config=SERIAL)  # the watch sees this process only: no rounds run ahead in children
            total = time.perf_counter() - t0
        finally:
            neighbourhood._replace, neighbourhood.improve = real_replace, real_improve
        placed = watch.within[0] + watch.over[0]
        print(f"room {n} robots, seed {seed}: plan {total:.2f} s, neighbourhood search {watch.search:.2f} s in "
              f"{watch.tries} tries ({watch.kept} kept), {placed} placements {watch.within[1] + watch.over[1]:.2f} s")
        print(f"  within their cap: {watch.within[0]} placements, {watch.within[1]:.2f} s")
        rest = watch.over[1] - watch.over[2] - watch.over[3]
        print(f"  over their cap (the try is lost there): {watch.over[0]} placements, {watch.over[1]:.2f} s "
              f"(first-choice timings {watch.over[2]:.2f} s, detour timings {watch.over[3]:.2f} s, "
              f"detour requests and checks {rest:.2f} s)")
        print(f"  detour timings beyond the cap: {watch.beyond[0]}, {watch.beyond[1]:.2f} s; timed to the cap "
              f"{watch.beyond[2]:.2f} s (at most {watch.beyond[1] - watch.beyond[2]:.2f} s to save)", flush=True)
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
