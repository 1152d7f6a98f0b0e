"""Prioritised planning in space and time: each robot keeps clear of the robots planned before it.

For each robot, in priority order (longest solo duration first):

1. **First choice, as planned alone.** Its QOPSO reference at the solo timing is kept when it
   stays ``2 radius + clearance`` from every robot already planned at every instant and its goal
   stays free once it parks there.
2. **Velocity tuning** (:mod:`.velocity_tuning`) along the same QOPSO path: waits and slower
   stretches anywhere along it, within the speed and acceleration limits, earliest arrival.
3. **Path alternatives** when that costs more than ``detour_gain`` seconds or is impossible: detours
   through via points beside the place where the robot waits or gets stuck (the caller builds them
   with the same smoothing, timing and exact clearance check as every reference), and a path
   around the robots parked at their goals; each is velocity tuned, the earliest arrival wins. With
   :attr:`Coordinator.meeting` (the planner's neighbourhood search) also beside the place where it
   would first meet another robot had it not made its longest wait (:func:`meeting_place`).
4. **Priority change on failure:** a robot that no option can place moves to the front of the
   order and the fleet is re-planned (at most ``max_reorders`` times); when it still fails a
   :class:`CoordinationError` names the robot, the robot in its way and the place.

Re-planning after a priority change (or in another priority order) does not start from nothing:
each placement is remembered with the trajectories it was planned against and the paths it looked
at (its footprint), and it is kept when placing it afresh would give the very same motion: a
first choice at its solo timing when every robot ahead keeps clear of it (exact check, both parked
at their ends); any other placement when every robot ahead that differs from those it was planned
against (added, changed or gone, old and new trajectory alike) never comes near its footprint, so
no conflict query, timing or detour of that placement can see the difference.

Plain numpy in, plain numpy out: no ROS. Times in samples of T seconds, lengths in metres.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Callable, Optional, Sequence

import numpy as np

from mrnav_planner.path.smoothing import Curve
from mrnav_planner.fleet.separation import first_conflict  # the exact separation check (used here, re-exported)
from mrnav_planner.fleet.traffic import Traffic
from mrnav_planner.fleet.velocity_tuning import Blocked, Stations, SweepTooLarge, Tuned, levels_for, tune


@dataclass
class Option:
    """One spatial path of a robot: ``curve`` (the checked reference polyline), its solo timing ``solo_xy``.

    ``waypoints`` (M, 2) [m] is the polyline the reference goes through, ``kind`` the curve kind,
    ``clearance`` its exact distance to obstacles [m], ``speed`` the nominal speed it was timed at [m/s],
    ``label`` what it is (``first choice``, ``detour via (x, y)``, ...). ``speed_cap``: where its solo timing drives
    tight turns slower (:mod:`mrnav_planner.path.corner_speed`), that speed cap along ``curve`` (arc lengths (G,)
    [m], speeds (G,) [m/s]), which every timing tuned along it keeps too; None: the nominal speed only. ``lane``:
    it is a lane beside the robot's first choice (:meth:`Coordinator._lanes_of`).
    """

    waypoints: np.ndarray
    curve: Curve
    solo_xy: np.ndarray
    solo_yaw: np.ndarray
    kind: str
    clearance: float
    speed: float
    label: str
    speed_cap: Optional[tuple] = None
    lane: bool = False


@dataclass
class Placed:
    """A robot's coordinated motion: positions ``xy`` (K+1, 2) [m], ``yaw`` [rad] every T from t = 0."""

    xy: np.ndarray
    yaw: np.ndarray
    option: Option
    waited: int
    notes: list = field(default_factory=list)


class CoordinationError(RuntimeError):
    """No timing nor detour places ``robot``: ``blocker`` (index or -1) is in its way near ``place`` [m]."""

    def __init__(self, robot: int, blocker: int, place: tuple, reason: str):
        self.robot, self.blocker, self.place, self.reason = robot, blocker, place, reason
        super().__init__(reason)


class CoordinationTimeout(CoordinationError):
    """The coordination took longer than :attr:`Settings.time_limit`."""


class CoordinationTooLarge(CoordinationError):
    """A robot's velocity tuning outgrew :data:`.velocity_tuning.MAX_SWEEP_BYTES` (a sample time too fine for its
    path): like a timeout, nothing more is tried."""


@dataclass(frozen=True)
class Settings:
    """Coordination settings: ``distance`` [m] centre to centre, ``dt`` [s], ``max_acceleration`` [m/s^2],
    ``max_wait`` [s] beyond the solo duration (at least the solo duration
    itself: on a long path a robot may have to let another one through a long shared stretch), ``detour_gain`` [s], ``detour_offsets`` [m], ``max_reorders``,
    ``max_searches`` quarter-orbit detour searches and ``max_detours`` timed detours per robot (once it has a
    timing), ``time_limit`` [s] for a run of the coordinator (0: none) and ``deadline`` (a :func:`time.monotonic`
    reading, 0: none) for the whole fleet plan: the planner's :func:`.space_time.coordinate` sets it from
    ``time_limit``, so that a run gives up once it is past, wherever the plan's attempts, orders and searches have
    spent the time before (each run measured alone, a 200-robot fleet ran 400 s past a 120 s limit). Quarter-orbit detour legs are searched for
    a robot with no timing at all, and with ``search_late`` [s] > 0 also for one whose best timing arrives more
    than that after the earliest it could (:meth:`Coordinator.place`'s floor; the planner's second attempt at a
    fleet the first could not place). With ``keep_starts_clear``, a robot blocked at its start by a robot placed
    before it that drives through that start makes the other keep clear of it (as of a robot parked there) in
    the run's later priority attempts, instead of only moving to the front (robots on each other's paths
    from their starts: each would otherwise block the other in turn). With ``avoid_later_starts`` every robot keeps
    clear of the starts of all robots after it in the priority order (but those starting near its own goal):
    revised prioritised planning (Cap et al., "Complete decentralized method for on-line multi-robot trajectory
    planning in well-formed infrastructures", ICAPS 2015), which places every robot of a well-formed fleet (each
    robot has a path that keeps clear of every other start and goal); the planner's last attempt. A start kept
    clear of is kept a little more than the distance (:meth:`Coordinator._kept_clear`)."""

    distance: float
    dt: float
    max_acceleration: float
    max_wait: float
    detour_gain: float
    detour_offsets: tuple
    max_reorders: int
    max_searches: int = 6
    max_detours: int = 8
    time_limit: float = 0.0
    deadline: float = 0.0
    search_late: float = 0.0
    keep_starts_clear: bool = False
    avoid_later_starts: bool = False
    lane_late: float = 0.0


_RING = 0.02  # [m] radius of a kept-clear start's ring (see Coordinator._kept_clear)
_MEMO = 4  # placements remembered per robot (the latest ones, of each rule: see keep_latest)


def clear_of(xy: np.ndarray, others: Sequence[np.ndarray], distance: float) -> bool:
    """True when ``xy`` keeps ``distance`` [m] from every trajectory of ``others`` at every instant."""
    return first_conflict(xy, others, distance) is None


def parked_across(curve: Curve, speed: float, dt: float, others: Traffic, distance: float) -> int:
    """Index into ``others`` of a robot that parks across ``curve`` before the robot can get past it, or -1.

    Such a robot makes every velocity tuning of the path at ``speed`` [m/s] (``dt`` [s] samples; any
    timing that keeps ``distance`` [m] at the samples: the coordinator passes the exact check's, which
    the tuning's own, with its margin, exceeds) end blocked, whatever its latest arrival: it
    parks for ever from sample ``e`` on within ``distance`` of a stretch [s_a, s_b] of the path at
    least one sample at full speed long (``speed * dt``: more stations than the robot moves in one
    sample, so it can never jump over them), and even at full speed from its start the robot is not
    beyond that stretch at sample max(e, 1) (``max(e, 1) * speed * dt < s_b``): from then on it
    stays before it. Decided from the curve's own vertices (the stations lie on its segments, and
    a segment between two vertices within the distance is within it), with 1e-6 m to spare: exact
    for sampled references (vertices every sample or closer), never a reject for a sparse polyline
    whose stretch near the robot holds fewer than two vertices. Cheap: one distance per vertex for
    each robot parked within reach of the path's box.
    """
    step = speed * dt * (1.0 + 1e-6) + 1e-9
    reach = distance - 1e-6
    xy, s = curve.xy, curve.s
    lo, hi = xy.min(0) - reach, xy.max(0) + reach
    for j in np.flatnonzero(np.all((others.lasts >= lo) & (others.lasts <= hi), axis=1)):
        inside = point_distances(xy, others.lasts[j]) <= reach
        if not inside.any():
            continue
        edge = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
        first, last = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1) - 1  # runs of vertices inside
        passed = max(int(others.ends[j]), 1) * step
        if np.any((s[last] - s[first] >= step) & (passed < s[last])):
            return int(j)
    return -1


def point_distances(points: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distances [m] (M,) from ``points`` (M, 2) to the point ``p`` (2,)."""
    d = points - p
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def _via_length(a: np.ndarray, via, b: np.ndarray) -> float:
    """Length [m] of the straight legs from ``a`` through ``via`` (a point (2,) or a chain (M, 2)) to ``b``."""
    if np.ndim(via) == 1:
        return math.dist(a, via) + math.dist(via, b)
    chain = np.vstack([a, via, b])
    return float(np.hypot(*np.diff(chain, axis=0).T).sum())


def _wait_place(tuned: Tuned) -> Optional[int]:
    """Sample index in the middle of the longest wait before arrival (None without waits)."""
    still = np.concatenate([[False], np.all(np.diff(tuned.xy, axis=0) == 0, axis=1)])
    still[-1] = False
    if not still.any():
        return None
    best, best_len, run_start = None, 0, None
    for k, s in enumerate(still):
        if s and run_start is None:
            run_start = k
        if not s and run_start is not None:
            if k - run_start > best_len:
                best, best_len = (run_start + k) // 2, k - run_start
            run_start = None
    return best


def meeting_place(tuned: Tuned, others: Sequence[np.ndarray], distance: float) -> Optional[np.ndarray]:
    """Where (2,) [m] the motion ``tuned`` would first come within ``distance`` [m] of one of ``others`` had it
    not made its longest wait (that stretch of still samples left out, the rest moved that much earlier); None
    without waits or without such a meeting.

    A robot that waits for another one coming its way head-on (or along its path further on) meets it there:
    via points beside that place let the two pass each other. The place where its solo timing first meets a
    robot, where detours are always looked for, is another one when an earlier robot crossed its path first.
    """
    still = np.concatenate([[False], np.all(np.diff(tuned.xy, axis=0) == 0, axis=1)])
    still[-1] = False
    if not still.any():
        return None
    edge = np.diff(np.concatenate([[0], still.astype(np.int8), [0]]))
    first, last = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)  # runs of still samples [first, last)
    j = int(np.argmax(last - first))  # the longest (the first of equal ones)
    skip = np.vstack([tuned.xy[:first[j]], tuned.xy[last[j]:]])
    k = first_conflict(skip, others, distance)
    return None if k is None else skip[min(k + 1, len(skip) - 1)]


def keep_latest(entries: list) -> None:
    """Trim a robot's memo ``entries`` (oldest first) to the latest ``_MEMO`` of each kind (placed with
    :attr:`Coordinator.meeting` or without), in place."""
    seen: dict = {}
    keep = []
    for e in reversed(entries):
        seen[e["meeting"]] = seen.get(e["meeting"], 0) + 1
        keep.append(seen[e["meeting"]] <= _MEMO)
    entries[:] = [e for e, k in zip(entries, reversed(keep)) if k]


def via_points(place: np.ndarray, heading: float, offsets: Sequence[float]) -> list:
    """Candidate via points (2,) [m] beside ``place``, perpendicular to ``heading`` [rad], both sides."""
    normal = np.array([-math.sin(heading), math.cos(heading)])
    along = np.array([math.cos(heading), math.sin(heading)])
    out = []
    for d in offsets:
        for side in (1.0, -1.0):
            out.append(place + side * d * normal)
    for d in offsets[:2]:  # diagonal ones, ahead of the place
        for side in (1.0, -1.0):
            out.append(place + (side * normal + along) * d / math.sqrt(2.0))
    return out


class Coordinator:
    """Prioritised space-time planning of a fleet (see the module docstring).

    Parameters
    ----------
    first : list of Option
        Each robot's first-choice (QOPSO) path, timed alone.
    detour : callable (robot index, via point (2,) or None, disc centres (D, 2), search: bool)
        -> (Option or None, searched: bool)
        Builds an alternative path (via the point, around the discs) with the planner's own
        smoothing, timing and exact clearance check; None when there is none. With ``search``
        False only straight legs to and from the via point are tried (cheap); ``searched`` tells
        whether a (costly) quarter-orbit search was run.
    settings : Settings
    progress : callable (str) -> None, optional
        Told about progress (at most about once a second).
    smooth : callable (Option) -> (Curve, deviation [m]) or None, optional
        A smooth curve through the vertices of an option's polyline that keeps the clearance to obstacles
        (None: it does not), and its largest distance from the polyline; velocity tuning then runs along it
        where that distance is within the sampling margin (see :meth:`tuning_curve`).
    """

    def __init__(self, first: Sequence[Option], detour: Callable, settings: Settings,
                 progress: Optional[Callable[[str], None]] = None, smooth: Optional[Callable] = None):
        self.first = list(first)
        self.detour = detour
        self.smooth = smooth
        self._curves: dict = {}  # id(option curve) -> (that curve, the curve its timings are tuned along)
        self.cfg = settings
        self.progress = progress
        self._last_report = time.monotonic()
        self._stations: dict = {}  # (id(curve), speed) -> (curve, Stations)
        # robot -> [(trajectories it was placed against {robot: xy}, Placed)], see :meth:`_reuse`
        self._memo: dict = {}
        self._rings: dict = {}  # robot -> the ring round its start (see _kept_clear)
        self._lane_chains: dict = {}  # robot -> its lanes beside its first choice (see _lanes_of)
        self._bays: dict = {}  # robot -> via points in the bays along its first choice (see _bays_of)
        self._looked: list = []  # the paths (solo_xy) the current :meth:`place` checked or tuned
        self._used_goals = False  # whether it built a path around the robots parked at their goals
        self.reused = 0  # placements kept by :meth:`_reuse` (for benchmarks and tests)
        self._boxes: dict = {}  # id(trajectory) -> (trajectory, its bounding box (2, 2)), see :meth:`_boxes_of`
        # with it, placements also look for detours beside where they would meet a robot had they not waited
        # (meeting_place); the planner sets it for its neighbourhood search. Placements remembered with it are
        # reused only with it, and those without only without (each placing afresh gives the motion again)
        self.meeting = False
        self.parked_skips = 0  # detours not velocity tuned because a parked robot bars them (:func:`parked_across`)
        self.margin = (2.0 * max(o.speed for o in first) * settings.dt) ** 2 / (4.0 * settings.distance) + 1e-3

    def _report(self, text: str) -> None:
        now = time.monotonic()
        if self.progress is not None and now - self._last_report >= 1.0:
            self._last_report = now
            self.progress(text)

    def solo_samples(self, i: int) -> int:
        return len(self.first[i].solo_xy) - 1

    def tuning_curve(self, option: Option) -> Curve:
        """The curve ``option``'s timings are tuned along: its polyline (the solo reference's samples), or with
        :attr:`smooth` the smooth curve through the polyline's vertices when that keeps the clearance to
        obstacles and leaves the polyline by no more than the sampling margin (so every conflict query and
        reuse rule that holds near the polyline holds for it). Along the polyline a robot slower than the solo
        timing turns by a whole vertex's angle at once, every few samples: its wheel speeds step."""
        return self._tuning(option)[0]

    def _tuning(self, option: Option) -> tuple:
        """(:meth:`tuning_curve` of ``option``, its largest distance from the option's polyline [m])."""
        got = self._curves.get(id(option.curve))
        if got is None or got[0] is not option.curve:
            smooth = self.smooth(option) if self.smooth is not None else None
            if smooth is not None and smooth[1] <= self.margin:
                got = (option.curve, smooth[0], float(smooth[1]))
            else:
                got = (option.curve, option.curve, 0.0)
            self._curves[id(option.curve)] = got
        return got[1], got[2]

    def _tune(self, option: Option, others: list, limit: int, give_up: bool = False, hold: int = 0,
              cruise_top: bool = False):
        key = (id(option.curve), option.speed, cruise_top)
        st = self._stations.get(key)
        if st is None or st[0] is not option.curve:  # one station profile per path, for every timing tried on it
            st = (option.curve, Stations(self.tuning_curve(option), option.speed, self.cfg.dt,
                                         levels_for(option.speed, self.cfg.dt, self.cfg.max_acceleration),
                                         cap=option.speed_cap, cap_length=option.curve.length, cruise_top=cruise_top))
            self._stations[key] = st
        st = st[1]
        res = tune(st, others, self.cfg.distance + self.margin, limit, give_up=give_up, hold=hold)
        if isinstance(res, Tuned) and not clear_of(res.xy, others, self.cfg.distance):
            return Blocked(tuple(res.xy[-1]), -1, res.arrival)  # pragma: no cover - margin covers it
        return with_start_heading(res, option) if isinstance(res, Tuned) else res

    def place(self, i: int, others: list, other_goals: np.ndarray,
              before: Optional[int] = None) -> "Placed | Blocked":
        """:meth:`_place`; a velocity tuning too large for memory raises :class:`CoordinationTooLarge` naming the
        robot."""
        try:
            return self._place(i, others, other_goals, before)
        except SweepTooLarge as exc:
            raise CoordinationTooLarge(i, -1, tuple(self.first[i].solo_xy[0]), str(exc)) from None

    def _place(self, i: int, others: list, other_goals: np.ndarray,
               before: Optional[int] = None) -> "Placed | Blocked":
        """Best motion of robot ``i`` among the trajectories ``others`` (parked at ``other_goals`` (P, 2)).

        With ``before`` [samples], only a motion arriving before it is wanted (the last pass,
        :mod:`.one_by_one`: the robot's arrival in the plan in hand): the search stops as soon as none can,
        detours that cannot are not tuned (once it has a motion arriving in time, at most ``max_detours`` are;
        until then every candidate is: a robot parked mid-corridor found its way past the others only at the
        13th), and
        quarter-orbit detours (and
        the path around the parked robots) are searched only when it is more than ``search_late`` late (the
        robot has a motion, so never for want of one); a Blocked answer then may mean only that."""
        opt = self.first[i]
        self._looked, self._used_goals = [opt.solo_xy], False
        trajectories, boxes = list(others), self._boxes_of(others)
        clash = first_conflict(opt.solo_xy, self._near(opt.solo_xy, trajectories, boxes), self.cfg.distance)
        if clash is None:
            return Placed(opt.solo_xy, opt.solo_yaw, opt, 0)
        others = Traffic(others)  # indexed once for every timing tried below
        # no path arrives before another robot last comes near the goal (every option ends there), nor
        # faster than the first choice alone: a timing within detour_gain of that is kept at once
        floor = max(self.solo_samples(i), others.last_time_near(opt.solo_xy[-1], self.cfg.distance + self.margin
                                                                - 1e-6) + 1)
        if before is not None and floor >= before:
            return Blocked(tuple(opt.solo_xy[-1]), -1, floor)  # nothing can arrive before it
        gain = int(round(self.cfg.detour_gain / self.cfg.dt))
        limit = self.solo_samples(i) + max(int(round(self.cfg.max_wait / self.cfg.dt)), self.solo_samples(i))
        res = self._tune(opt, others, limit)
        best: "tuple[Tuned, Option] | None" = (res, opt) if isinstance(res, Tuned) else None
        if best is not None and best[0].arrival <= floor + gain and (before is None or best[0].arrival < before):
            return Placed(res.xy, res.yaw, opt, res.waited)
        # Where to look for detours: where the solo timing meets another robot, and where the tuned
        # timing waits (or where the robot gets stuck).
        places = [min(clash, len(opt.solo_xy) - 1)]
        if isinstance(res, Tuned):
            k = _wait_place(res)
            if k is not None:
                places.append(int(np.argmin(np.hypot(*(opt.solo_xy - res.xy[k]).T))))
                m = meeting_place(res, self._near(res.xy, trajectories, boxes), self.cfg.distance) \
                    if self.meeting else None
                if m is not None:
                    places.append(int(np.argmin(np.hypot(*(opt.solo_xy - m).T))))
        else:
            places.append(int(np.argmin(np.hypot(*(opt.solo_xy - np.asarray(res.station_xy)).T))))
        candidates = []
        for k in dict.fromkeys(places):
            p = opt.solo_xy[k]
            d = opt.solo_xy[min(k + 1, len(opt.solo_xy) - 1)] - opt.solo_xy[max(k - 1, 0)]
            heading = math.atan2(d[1], d[0]) if np.any(d) else float(opt.solo_yaw[k])
            candidates += via_points(p, heading, self.cfg.detour_offsets)
        a, b = opt.solo_xy[0], opt.solo_xy[-1]
        step = opt.speed * self.cfg.dt
        # shortest first: once even straight legs at full speed cannot arrive earlier, stop looking
        candidates.sort(key=lambda v: math.dist(a, v) + math.dist(v, b))
        plan_b = [(v, None) for v in candidates]
        late = int(round(self.cfg.search_late / self.cfg.dt)) if self.cfg.search_late > 0 else -1

        def searching() -> bool:  # whether (costly) quarter-orbit detours are searched now
            if before is not None:  # the robot has a motion already, arriving at ``before``: searched when late
                return late >= 0 and min(before, best[0].arrival if best is not None else before) - floor > late
            return best is None or (late >= 0 and best[0].arrival - floor > late)

        if best is None and len(other_goals) and (before is None or searching()):
            plan_b.append((None, other_goals))
        searches = tuned_count = 0

        def wanted() -> float:  # a detour must arrive before this [samples] to be kept
            bar = best[0].arrival - gain if best is not None else math.inf
            return bar if before is None else min(bar, before)

        def try_all(plan_b: list, lanes: bool = False, check: Optional[Callable] = None) -> None:
            # each candidate in turn; best: the earliest (with ``check``, only a timing it accepts: xy, yaw -> bool)
            nonlocal best, searches, tuned_count
            for via, discs in plan_b:
                if via is not None and (best is not None or before is not None):
                    if max(_via_length(a, via, b) / step, floor) >= wanted():
                        if lanes:
                            continue
                        return
                # quarter-orbit searches (expensive) only while the robot has no timing at all
                search = searching() and (via is None or searches < self.cfg.max_searches)
                self._used_goals |= discs is not None
                if lanes:
                    alt, searched = self._lane(i, via, search, rejoin=before is not None)
                else:
                    alt, searched = self.detour(i, via, discs if discs is not None else np.zeros((0, 2)), search)
                searches += bool(searched and via is not None)
                if alt is None:
                    continue
                if len(alt.solo_xy) - 1 >= wanted():
                    continue  # cannot beat the best so far (or arrive before ``before``) even without waiting
                self._looked.append(alt.solo_xy)
                if first_conflict(alt.solo_xy, self._near(alt.solo_xy, trajectories, boxes), self.cfg.distance) is None:
                    r = Tuned(alt.solo_xy, alt.solo_yaw, len(alt.solo_xy) - 1, 0)
                else:
                    if not lanes and best is not None and (before is None or best[0].arrival < before) \
                            and tuned_count >= self.cfg.max_detours:
                        return
                    tuned_count += 1
                    # decided on the polyline's vertices (the tuning curve's knots), the distance less the tuning
                    # curve's deviation from the polyline: a robot parked across the polyline so is across the tuning
                    # curve too
                    if parked_across(alt.curve, alt.speed, self.cfg.dt, others,
                                     self.cfg.distance - self._tuning(alt)[1]) >= 0:
                        self.parked_skips += 1
                        continue  # no timing along it keeps clear of that robot (see parked_across)
                    # only a timing counts here (where a detour gets stuck is not used): stop once it cannot arrive
                    # in time to be kept (before best - gain, see below)
                    bar = limit if best is None else best[0].arrival - gain - 1
                    r = self._tune(alt, others, bar if before is None else min(bar, before - 1), give_up=True)
                if isinstance(r, Tuned) and r.arrival < wanted() and (check is None or check(r.xy, r.yaw)):
                    best = (r, alt)

        try_all(plan_b)
        lanes_late = int(round(self.cfg.lane_late / self.cfg.dt)) if self.cfg.lane_late > 0 else -1

        def still_late() -> bool:  # no timing at all, or one more than lane_late late
            arrival = None if best is None else best[0].arrival if before is None else min(best[0].arrival, before)
            return lanes_late >= 0 and (arrival is None or arrival - floor > lanes_late)

        # still late in a narrow way: detours via the bays along its path, wherever they lie (the via points beside
        # the meeting place miss a bay away from it), shortest first
        if still_late() and self._bays_of(i):
            searches = 0  # (their own budget of quarter-orbit legs: a bay is entered round a wall's corner)
            try_all(sorted(((v, None) for v in self._bays_of(i)), key=lambda c: math.dist(a, c[0]) + math.dist(c[0], b)),
                    check=getattr(self.detour, "wheel_steps_ok", None))
        # still late where walls are close: lanes beside its own path (a robot met head-on in an aisle), each of them
        if still_late() and self._walled_in(opt.solo_xy, places):
            try_all([(v, None) for v, _label, _offset in self._lanes_of(i)], lanes=True)
        if best is None:
            return res
        tuned, chosen = best
        if before is not None and tuned.arrival >= before:
            return Blocked(tuple(tuned.xy[-1]), -1, tuned.arrival)
        return Placed(tuned.xy, tuned.yaw, chosen, tuned.waited)

    def _walled_in(self, xy: np.ndarray, places: Sequence[int]) -> bool:
        """Whether the path ``xy`` (K, 2) [m] runs between walls at one of the samples ``places``: an obstacle or wall
        (the detour builder's safe model) within three distances on either side of it, as in an aisle or corridor.
        Lanes are tried only there: in the open the via points' detours pass a robot met head-on."""
        model = getattr(self.detour, "model", None)
        if model is None:
            return False
        reach = 3.0 * self.cfg.distance
        for k in places:
            d = xy[min(k + 1, len(xy) - 1)] - xy[max(k - 1, 0)]
            n = np.hypot(*d)
            if n == 0.0:
                continue
            side = reach * np.array([-d[1], d[0]]) / n
            p = np.vstack([xy[k], xy[k]])
            if not model.segments_free(p, p + np.vstack([side, -side])).any():
                return True
        return False

    def _bays_of(self, i: int) -> list:
        """Via points (2,) [m] in the bays along robot ``i``'s first choice (:func:`.bays.bay_points`, on the detour
        builder's safe model; none without one), found once per robot."""
        got = self._bays.get(i)
        if got is None:
            from mrnav_planner.fleet import bays

            model = getattr(self.detour, "model", None)
            got = [] if model is None else bays.bay_points(model, self.first[i].solo_xy, self.cfg.distance)
            self._bays[i] = got
        return got

    def _lanes_of(self, i: int) -> list:
        """Robot ``i``'s lanes beside its first choice, (via points (M, 2) [m], label, offset [m]) each: the first
        choice shifted ``offset``, one distance plus 5 cm to its right and to its left, and half that, each narrowed
        where the walls come close (:func:`.lanes.clipped_lane`, on the detour builder's safe model); none without a
        model."""
        got = self._lane_chains.get(i)
        if got is None:
            from mrnav_planner.fleet import lanes

            model = getattr(self.detour, "model", None)
            xy, got = self.first[i].solo_xy, []
            if model is not None:
                full = self.cfg.distance + 0.05
                for offset in (full, -full, 0.5 * full, -0.5 * full):
                    v = lanes.clipped_lane(xy, offset, self.cfg.distance, model.points_free, model.segments_free)
                    if v is not None:
                        side = "right" if offset > 0 else "left"
                        got.append((v, f"a lane {abs(offset):.2f} m to the {side} (narrower where walls are close)",
                                    offset))
            self._lane_chains[i] = got
        return got

    def _lane(self, i: int, via: np.ndarray, search: bool, rejoin: bool) -> tuple:
        """(option or None, whether a search was made) of robot ``i``'s lane ``via`` (one of :meth:`_lanes_of`),
        labelled and marked a lane. With ``rejoin``, where no reference can be built along it, the same lane
        rejoining the path at its tight turns (:func:`.lanes.clipped_lane` with ``rejoin``: the via points left out
        there can leave a leg through a wall) is built instead, when it differs. (Only in the last pass,
        :mod:`.one_by_one`, where a motion is kept only when the plan gets better: placing the fleet with them makes
        a first attempt succeed that failed, and so ends the search before the attempt that did better, as a user's
        warehouse did, sum of arrivals 555.3 -> 596.2 s.)"""
        from mrnav_planner.fleet import lanes

        label, offset = next((label, offset) for v, label, offset in self._lanes_of(i) if v is via)
        none = np.zeros((0, 2))
        alt, searched = self.detour(i, via, none, search, True)  # (its legs checked, see lanes.clipped_lane)
        if alt is None and rejoin:
            model = self.detour.model
            rejoined = lanes.clipped_lane(self.first[i].solo_xy, offset, self.cfg.distance, model.points_free,
                                          model.segments_free, rejoin=True)
            if rejoined is not None and (rejoined.shape != via.shape or not np.array_equal(rejoined, via)):
                alt, also = self.detour(i, rejoined, none, search, True)
                searched |= also
                label = label[:-1] + ", on the path at tight turns)"
        if alt is not None:
            alt.label, alt.lane = label, True
        return alt, searched

    def _later_starts(self, i: int, later: Sequence[int]) -> list:
        """The robots of ``later`` whose starts robot ``i`` keeps clear of with :attr:`Settings.avoid_later_starts`:
        all but those starting within the distance (and the ring, see :meth:`_kept_clear`) of ``i``'s goal, where it
        parks for ever (such a robot has to leave before ``i`` arrives; its own tuning sees to that)."""
        goal = self.first[i].solo_xy[-1]
        return [k for k in later if math.dist(self.first[k].solo_xy[0], goal) >= self.cfg.distance + _RING]

    def _kept_clear(self, i: int, starts: Sequence[int]) -> list:
        """One-sample trajectories that stand for the starts of the robots ``starts`` while robot ``i`` keeps clear
        of them: three points ``_RING`` [m] from each start, 120 degrees apart. Keeping the distance from each
        keeps about distance + ``_RING`` / 2 from the start, so the robot starting there can still wait at it
        when it is tuned later with the tuning's margin (a robot that skimmed the bare start at the distance
        would block it there). The bare start where the ring would come within the distance of ``i``'s own
        start (``i`` could not even stand there)."""
        own = self.first[i].solo_xy[0]
        out: list = []
        for k in starts:
            ring = self._rings.get(k)
            if ring is None:
                start = self.first[k].solo_xy[0]
                ring = self._rings[k] = [start[None] + _RING * np.array([[math.cos(a), math.sin(a)]])
                                         for a in (0.5 * math.pi, 0.5 * math.pi + 2.0 * math.pi / 3.0,
                                                   0.5 * math.pi + 4.0 * math.pi / 3.0)]
            if min(math.dist(own, p[0]) for p in ring) < self.cfg.distance:
                ring = [self.first[k].solo_xy[:1]]
            out += ring
        return out

    def _boxes_of(self, trajectories: Sequence[np.ndarray]) -> np.ndarray:
        """Bounding boxes (J, 2, 2) [m] of ``trajectories`` ([j, 0] lower corner, [j, 1] upper), each computed once
        per trajectory array (kept with it, so its id stays its own)."""
        out = np.empty((len(trajectories), 2, 2))
        for j, t in enumerate(trajectories):
            got = self._boxes.get(id(t))
            if got is None or got[0] is not t:
                got = self._boxes[id(t)] = (t, np.array([t.min(0), t.max(0)]))
            out[j] = got[1]
        return out

    def _near(self, xy: np.ndarray, trajectories: list, boxes: np.ndarray) -> list:
        """The trajectories whose bounding box comes within the required distance of ``xy``'s: the very ones
        :func:`first_conflict` looks at (the same comparisons, the same order), found from cached boxes."""
        lo, hi = xy.min(0) - self.cfg.distance, xy.max(0) + self.cfg.distance
        far = np.any(hi < boxes[:, 0], axis=1) | np.any(boxes[:, 1] < lo, axis=1)
        return [trajectories[j] for j in np.flatnonzero(~far)]

    def _reuse(self, i: int, ahead: dict) -> Optional[Placed]:
        """A remembered placement of robot ``i`` that placing it afresh among ``ahead`` ({robot: xy}) would
        give again, or None (see the module docstring)."""
        for memo in reversed(self._memo.get(i, ())):
            if memo["meeting"] != self.meeting:
                continue  # placed by the other rule (see __init__)
            against, got = memo["against"], memo["placed"]
            differ = [xy for j, xy in ahead.items() if against.get(j) is not xy]
            if memo["solo"]:  # the first choice is kept exactly when it is clear of every robot ahead
                if not differ or clear_of(got.xy, differ, self.cfg.distance):
                    self.reused += 1
                    return got
                continue
            gone = [xy for j, xy in against.items() if ahead.get(j) is not xy]
            if memo["goals"] and set(ahead) != set(against):
                continue  # its path around the parked robots would go round other discs
            if all(self._far_from(memo, xy) for xy in differ + gone):
                self.reused += 1
                return got
        return None

    def _far_from(self, memo: dict, xy: np.ndarray) -> bool:
        """True when no sample of ``xy`` comes near enough to the footprint of ``memo`` to show in any of
        its conflict queries: farther than distance + margin + both sample spacings [m] (the footprint's
        at least one sample at full speed: the velocity tuning's coarse stations are that far apart), and
        with :attr:`smooth` one margin more (the tuning curve leaves the footprint's polylines by at most
        that, see :meth:`tuning_curve`)."""
        if "tree" not in memo:
            from scipy.spatial import cKDTree

            pts = np.vstack(memo["looked"])
            memo["tree"] = cKDTree(pts)
            memo["step"] = max(float(np.hypot(*np.diff(p, axis=0).T).max()) if len(p) > 1 else 0.0
                               for p in memo["looked"])
        xy = np.asarray(xy, dtype=float)
        step = float(np.hypot(*np.diff(xy, axis=0).T).max()) if len(xy) > 1 else 0.0
        full = max(o.speed for o in self.first) * self.cfg.dt
        reach = self.cfg.distance + self.margin * (1 if self.smooth is None else 2) + max(memo["step"], full) + \
            step + 1e-6
        d, _ = memo["tree"].query(xy, k=1, distance_upper_bound=reach)
        return bool(np.all(np.isinf(d)))

    def _remember(self, i: int, ahead: dict, got: Placed) -> None:
        entries = self._memo.setdefault(i, [])
        solo = got.xy is self.first[i].solo_xy
        entries.append({"against": dict(ahead), "placed": got, "solo": solo, "looked": list(self._looked),
                        "goals": self._used_goals, "meeting": self.meeting})
        keep_latest(entries)

    def past_deadline(self) -> bool:
        """Whether the whole fleet plan's :attr:`Settings.deadline` (if any) has passed."""
        return bool(self.cfg.deadline) and time.monotonic() > self.cfg.deadline

    def run(self, order: Sequence[int], bound: Optional[tuple] = None,
            floors: Optional[Sequence[int]] = None, reorders: Optional[int] = None,
            stage: str = "coordination") -> tuple[list, list, list]:
        """Place every robot; returns (placed per robot index, final order, notes).

        ``reorders`` (default ``settings.max_reorders``) caps the priority changes of this run; ``stage`` names the
        run in the progress lines (``<stage>: 12/24 robots placed``).

        With ``bound`` (makespan, sum of arrivals) [samples] of a fleet plan already in hand, the run
        stops (:class:`CoordinationError`) as soon as it can no longer beat it (lexicographically):
        robots not yet placed are counted at ``floors`` [samples] each (default: their first
        option's solo duration), a lower bound of their arrival.
        """
        n = len(self.first)
        order = list(order)
        notes: list = []
        t0 = time.monotonic()
        floor = [self.solo_samples(i) for i in range(n)] if floors is None else list(floors)
        clear_of_starts: dict = {}  # robot -> robots whose starts it keeps clear of (see Settings.keep_starts_clear)
        budget = (self.cfg.max_reorders if reorders is None else reorders) + 1
        attempt = -1
        while attempt + 1 < budget + sum(len(v) for v in clear_of_starts.values()):
            attempt += 1
            placed: dict = {}
            failed = None
            for rank, i in enumerate(order):
                if bound is not None and rank:
                    rest = [floor[j] for j in order[rank:]]
                    done = [len(placed[j].xy) - 1 for j in order[:rank]]
                    if (max(done + rest), sum(done) + sum(rest)) >= tuple(bound):
                        raise CoordinationError(i, -1, tuple(self.first[i].solo_xy[0]),
                                                f"cannot beat the fleet plan in hand ({rank}/{n} robots placed)")
                if self.past_deadline() or (not self.cfg.deadline and self.cfg.time_limit > 0
                                            and time.monotonic() - t0 > self.cfg.time_limit):
                    raise CoordinationTimeout(i, -1, tuple(self.first[i].solo_xy[0]),
                                              f"gave up after {self.cfg.time_limit:g} s of coordination "
                                            f"(priority attempt {attempt + 1}, {rank}/{n} robots placed)")
                ahead = {j: placed[j].xy for j in order[:rank]}
                starts = self._later_starts(i, order[rank + 1:]) if self.cfg.avoid_later_starts \
                    else clear_of_starts.get(i, ())
                got = self._reuse(i, ahead) if not starts else None
                if got is None:
                    others = list(ahead.values()) + self._kept_clear(i, starts)
                    goals = np.array([xy[-1] for xy in others]) if others else np.zeros((0, 2))
                    got = self.place(i, others, goals)
                    if isinstance(got, Blocked):
                        failed = (i, got, order[:rank])
                        break
                    if not starts:
                        self._remember(i, ahead, got)
                placed[i] = got
                self._report(f"{stage}: {rank + 1}/{n} robots placed" +
                             (f" (priority changed {attempt} time(s))" if attempt else ""))
            if failed is None:
                kept = sum(len(v) for v in clear_of_starts.values())
                if attempt - kept:
                    notes.append(f"priority order changed {attempt - kept} time(s) to place every robot")
                if kept:
                    notes.append(f"{len(clear_of_starts)} robot(s) kept clear of the starts of {kept} robot(s) "
                                 f"placed after them")
                return [placed[i] for i in range(n)], order, notes
            i, blocked, before = failed
            last = (i, blocked, before)
            if self.cfg.keep_starts_clear and 0 <= blocked.blocker < len(before):
                b = before[blocked.blocker]
                if i not in clear_of_starts.get(b, ()) and \
                        first_conflict(self.first[i].solo_xy[:1], [placed[b].xy], self.cfg.distance) is not None:
                    clear_of_starts.setdefault(b, []).append(i)  # the same order again, b keeping clear of i's start
                    continue
            if order[0] == i:
                break
            order = [i] + [j for j in order if j != i]
        i, blocked, before = last
        blocker = before[blocked.blocker] if 0 <= blocked.blocker < len(before) else -1
        if blocker < 0 and before:
            blocker = before[-1]
        raise CoordinationError(i, blocker, blocked.station_xy, "no waiting, slowing down, detour or "
                                "priority change keeps the robots apart")


def with_start_heading(tuned: Tuned, option: Option) -> Tuned:
    """``tuned`` (a timing along ``option``'s tuning curve) with the heading ``option``'s own reference leaves its
    start along [rad] (its yaw at its last sample before it moves: after a turn in place, if it has one) at the
    samples it stands at the start before it moves. The tuning curve's heading there is its first chord's (or its
    smooth curve's), a few mrad off the start yaw a reference that leaves along it has: a robot given a start yaw
    then began with that heading error. (A turn in place is added to the tuned motion afterwards, as to the solo
    reference.)"""
    xy, solo = tuned.xy, option.solo_xy
    if not len(xy) or not np.array_equal(xy[0], solo[0]):
        return tuned
    leaves = np.flatnonzero(np.any(solo != solo[0], axis=1))
    moved = np.flatnonzero(np.any(xy != xy[0], axis=1))
    if not len(leaves) or not len(moved):
        return tuned
    yaw = np.array(tuned.yaw, dtype=float)
    yaw[:int(moved[0])] = float(option.solo_yaw[int(leaves[0]) - 1])
    return Tuned(xy=xy, yaw=yaw, arrival=tuned.arrival, waited=tuned.waited)


def option_of(xy: np.ndarray, yaw: np.ndarray, speed: float, waypoints: Optional[np.ndarray] = None,
              kind: str = "polyline", clearance: float = math.inf, label: str = "first choice") -> Option:
    """An :class:`Option` from a solo-timed reference: ``xy`` (K+1, 2) [m], ``yaw`` (K+1,) [rad] every T,
    timed at ``speed`` [m/s]; its curve is the reference polyline itself (the exactly checked one)."""
    from mrnav_planner.path.smoothing import polyline_curve

    xy = np.asarray(xy, dtype=float)
    return Option(waypoints=xy if waypoints is None else np.asarray(waypoints, dtype=float),
                  curve=polyline_curve(xy), solo_xy=xy, solo_yaw=np.asarray(yaw, dtype=float), kind=kind,
                  clearance=clearance, speed=max(float(speed), 1e-6), label=label)


def _no_detour(i, via, discs, search=True):
    return None, False


def place_one(option: Option, others: Sequence[np.ndarray], static_discs: np.ndarray, settings: Settings,
              offset: int = 0, detour: Optional[Callable] = None) -> "Placed | Blocked":
    """Place ONE robot against fixed timed trajectories of the others (the entry point of live re-planning).

    Parameters
    ----------
    option : Option
        The robot's path from its current state (see :func:`option_of`): ``solo_xy[0]`` is where it is
        now, ``solo_yaw[0]`` its heading.
    others : sequence of (K_j, 2) arrays [m]
        The other robots' timed positions every T from the *same* time origin as ``offset``; each is
        parked at its last sample afterwards.
    static_discs : (D, 2) array [m]
        Centres of stopped robots (parked for ever, same radius as the robot).
    settings : Settings
    offset : int
        Sample of ``others`` at which the robot starts (``others`` are read from ``offset`` on).
    detour : callable, optional
        The :class:`Coordinator` detour builder (robot index 0 is this robot); none: the path is kept
        and only waits and speed changes are used.

    Returns
    -------
    Placed (``xy`` every T from the robot's start, i.e. from sample ``offset`` of ``others``) or Blocked.
    The result keeps ``settings.distance`` from every other robot at every instant (exact check).
    """
    off = max(int(offset), 0)
    trajs = [np.asarray(t, dtype=float)[min(off, len(t) - 1):] for t in others]
    discs = np.asarray(static_discs, dtype=float).reshape(-1, 2)
    trajs += [c[None, :] for c in discs]
    goals = np.array([t[-1] for t in trajs]) if trajs else np.zeros((0, 2))
    coord = Coordinator([option], detour or _no_detour, settings)
    return coord.place(0, trajs, goals)
