"""Re-plan one robot of a running fleet: from where it will be, against the others' current timed plans.

At the switch time ``t_s`` (a little after now, so that the new plan reaches the controller first)
the robot is where its current track puts it, with that track's speed and heading. The new
reference is

1. the current track up to ``t_s`` (unchanged: the controller keeps following it until ``t_s``),
2. a smooth stop along the current track (:mod:`.stopping`; a turn in place in progress ends
   smoothly too; nothing when the robot stands still), or, for a goal near where the current track comes to rest
   (``DRIVE_ON_M``), the current track on to there, no stop (when that arrives no later, or goals are streamed),
3. from the stopping point, the QOPSO path to the new goal (quarter orbits, PSO, smoothing and
   timing of :mod:`mrnav_planner.path.solo`, with a turn in place first when the heading where it stops
   (the current track's, which the controller follows up to there) is off the path by more than
   ``turn_threshold``, and a final one to a goal yaw), placed by the fleet coordinator
   (:class:`mrnav_planner.fleet.coordination.Coordinator`: first choice, waits and slow-downs,
   detours) against the other robots' tracks, which stay fixed. When the start turn would delay
   the placed motion into another robot, the turn comes first and the motion is placed against the
   others from the turn's end on; it never drives off without its turn. A stopping point inside the
   planner's inflated model (a path keeps exactly radius + clearance, the model a little more) is
   planned from the free point beside it, the path from the stopping point checked exactly. Stopped
   robots are static discs in the obstacle model (radius: a robot's radius plus the planner's
   inflation).

The result is checked as the controller will use it (:mod:`.feasibility`): from the sample before
the switch on, no wheel speed beyond the limit (a jump in position or heading), else the re-plan is
refused with the reason.

Plain numpy, no ROS; times in seconds, lengths in metres.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math
import time
from typing import Optional

import numpy as np

from mrnav_sim.model.geometry import Circle
from mrnav_sim.model.scenario import RobotTask, Scenario

from mrnav_planner.config import PlannerConfig
from mrnav_planner.errors import PlanningError
from mrnav_planner.fleet import coordination
from mrnav_planner.fleet import steady_speeds
from mrnav_planner.path.clearance import SafeModel, exact_clearance
from mrnav_planner.fleet.coordinator_setup import (TurningCoordinator, as_option, coordination_settings, detour_builder,
                                                   smoother, tuned_with_turns)
from mrnav_planner.path.solo import plan_single, ramp_time, timed_reference
from mrnav_planner.live.feasibility import wheel_speed_problem
from mrnav_planner.live.fleet_table import FleetTable, Track, chord_headings
from mrnav_planner.live import blend
from mrnav_planner.live.stopping import MAX_RAMP_FACTOR, heading_at, stop_along
from mrnav_planner.path.smoothing import polyline_curve


LATER_S = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
"""[s] later switch times tried after ``t_s`` when no motion from there keeps clear of the others (the robot stands
where they are about to pass, e.g. in a doorway): it keeps to its current track meanwhile, which the others' plans
already keep clear of, as long as that track keeps clear of the stopped robots too."""

DRIVE_ON_M = 1.0
"""[m] a new goal this close to where the robot's current plan comes to rest (its destination, or a wait on the way)
is also planned from there, the robot driving on along its plan without a stop (:meth:`LivePlanner.replan`): goals
streamed every half second (a followed target) kept a robot standing, every re-plan starting with a stop."""

CLOSE_START_M = 0.01
"""[m] a robot re-planned from where it stopped may stand up to this much closer than radius + clearance to an
obstacle or wall (its tracking error); its path then keeps at least what it has there."""


class _NoTiming(PlanningError):
    """A path, but no timing along it (nor detour) that keeps clear of the others from the switch asked."""


@dataclass(frozen=True)
class Replanned:
    """A re-planned robot: its whole new ``track`` (the old one up to ``switch_s``), the planned
    ``arrival_s`` [s], the wall-clock ``seconds`` it took and ``notes`` on what was done."""

    track: Track
    switch_s: float
    arrival_s: float
    seconds: float
    notes: tuple


class LivePlanner:
    """Re-planning of single robots in one scenario's workspace (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        Workspace, obstacles, robot model, sample time and nominal speed (its robot list is not used).
    config : PlannerConfig
    seed : int
        Seed of the PSO; each re-plan draws from one generator, so a sequence of re-plans is reproducible.
    """

    def __init__(self, scenario: Scenario, config: PlannerConfig, seed: int = 0) -> None:
        self.scn = scenario
        self.cfg = config
        self.model = SafeModel.build(scenario.workspace.bounds, scenario.obstacles,
                                     scenario.safety_radius + config.margin, config.polygon_sides)
        self.settings = coordination_settings(scenario, config)
        self.rng = np.random.default_rng(seed)
        # per robot, its latest track driven through a rest, the track before that and when the two part [s]
        self._blends: dict = {}

    @property
    def separation(self) -> float:
        """Centre distance [m] two robots keep: two radii + clearance."""
        return self.settings.distance

    def _stop(self, track: Track, t_s: float) -> Track:
        """The smooth stop along ``track`` from ``t_s`` [s] within the wheel acceleration limit."""
        return stop_along(track, t_s, self.scn.sample_time, self.cfg.ramp_time,
                          max_acceleration=self.cfg.max_acceleration, robot=self.scn.robot)

    def stop(self, table: FleetTable, robot: str, t_s: float) -> Track:
        """Robot ``robot``'s track with a smooth stop from ``t_s`` [s] on (cancel: it holds where it stops)."""
        old = table.tracks[robot]
        return old.then(self._stop(old, t_s))

    def _turn_first(self, first: coordination.Option, local: Scenario, task: RobotTask, model: SafeModel,
                    others_at, t1: float, horizon: int):
        """Place the motion after the start turn of ``first`` against the others from the turn's end on: the turn
        (standing at the start, ``R`` samples) first, then the placed motion. A Blocked result when the robot
        cannot stand there for its turn, or nothing places the motion after it; None when ``first`` has no start
        turn. ``others_at(t0, count)`` gives the others' trajectories from ``t0`` [s]."""
        xy, yaw = first.solo_xy, first.solo_yaw
        turn = 0
        while turn < len(xy) - 1 and np.array_equal(xy[turn + 1], xy[0]) and yaw[turn + 1] != yaw[turn]:
            turn += 1
        if turn == 0:
            return None
        dt = self.scn.sample_time
        standing = others_at(t1, turn + 1)
        if not coordination.clear_of(xy[: turn + 1], [o[: turn + 1] for o in standing], self.separation):
            return coordination.Blocked(tuple(xy[0]), -1, 0)
        rest = replace(first, solo_xy=xy[turn:], solo_yaw=yaw[turn:], curve=polyline_curve(xy[turn:]))
        turned = replace(task, start_yaw=float(yaw[turn]))  # facing along the path: detours turn again if they must
        local = replace(local, robots=(turned,))
        coord = TurningCoordinator([rest], detour_builder(local, self.cfg, model), self.settings, None,
                                   lambda i, p, h: tuned_with_turns(local, self.cfg, i, p, h), smoother(local))
        others = others_at(t1 + turn * dt, horizon)
        placed = coord.place(0, others, np.array([o[-1] for o in others]) if others else np.zeros((0, 2)))
        if not isinstance(placed, coordination.Placed):
            return placed
        return coordination.Placed(np.vstack([xy[: turn + 1], placed.xy[1:]]),
                                   np.concatenate([yaw[: turn + 1], placed.yaw[1:]]), placed.option,
                                   placed.waited, placed.notes)

    def _first_choice(self, local: Scenario, task: RobotTask, model: SafeModel, obstacles: list,
                      notes: list) -> coordination.Option:
        """The QOPSO path from where the robot stands; the planner adds a turn in place at its start when the
        robot's heading (``task.start_yaw``) is off the path, and at its goal for ``task.goal_yaw``."""
        rng = np.random.default_rng(self.rng.integers(2 ** 63))
        start = np.asarray(task.start, dtype=float)
        q = None if model.points_free(start[None])[0] else self._free_near(model, start, task.start_yaw)
        if q is None:
            single = plan_single(local, self.cfg, task, model, obstacles, rng)
            notes.extend(n for n in single.notes if "turn" in n)
            return as_option(single.timed, single.waypoints, single.curve, single.clearance, "first choice")
        # A robot stopping on a path that keeps exactly radius + clearance from an obstacle can stand inside the
        # planner's (slightly larger, polygonal) inflated model, where no quarter-orbit cell is reachable: plan
        # from the free point next to it, then time and check exactly the path from where it stands
        single = plan_single(replace(local, robots=(replace(task, start=tuple(q)),)), self.cfg,
                              replace(task, start=tuple(q)), model, obstacles, rng)
        # From where it stands straight on along the path, without the few millimetres' hop to the free point: the
        # hop's direction is usually not the path's, and the cusp at its end (a reversal where the path leads back)
        # had to be driven at a crawl (0.012 m/s: 280 s for a 30 s plan) or was refused as unreachable. The hop
        # is kept only where the straight way does not pass the exact clearance check.
        # A robot that stopped up to CLOSE_START_M closer than radius + clearance (its tracking error) cannot keep
        # it at its first sample: its path keeps at least what it has where it stands.
        here = exact_clearance(start[None], local.workspace.bounds, obstacles)
        keep = here if local.safety_radius - CLOSE_START_M <= here < local.safety_radius - 1e-9 else None
        if keep is not None:
            notes.append(f"stopped {(local.safety_radius - here) * 1000:.1f} mm closer than radius + clearance to "
                         f"an obstacle or wall: its path keeps at least {here:.4f} m")
        sub: list = []
        for path in (np.vstack([start, single.waypoints[1:]]), np.vstack([start, single.waypoints])):
            if len(path) < 2:
                continue
            sub = []
            try:
                timed, kind, clear = timed_reference(local, self.cfg, path, obstacles, sub, task, keep)
                break
            except ValueError as exc:
                reason = str(exc)
        else:
            raise PlanningError(task.name, f"no safe reference from where it stops: {reason}")
        notes.extend(n for n in sub if "turn" in n)
        notes.append(f"starts {math.dist(start, q) * 100:.0f} cm inside the planner's inflated obstacles: planned "
                     "from the free point beside it")
        return as_option(timed, path, kind, clear, "first choice")

    @staticmethod
    def _free_near(model: SafeModel, p: np.ndarray, heading: Optional[float]) -> Optional[np.ndarray]:
        """The free point of ``model`` nearest ``p`` (2,) [m] within 8 cm (ahead of ``heading`` [rad] first)."""
        ang = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
        if heading is not None:
            ang = ang[np.argsort(np.abs(np.angle(np.exp(1j * (ang - heading)))), kind="stable")]
        for radius in (0.005, 0.01, 0.02, 0.03, 0.05, 0.08):
            pts = p + radius * np.column_stack([np.cos(ang), np.sin(ang)])
            free = np.flatnonzero(model.points_free(pts))
            if len(free):
                return pts[free[0]]
        return None

    def replan(self, table: FleetTable, robot: str, goal, t_s: float, heading: Optional[float] = None,
               goal_yaw: Optional[float] = None, keep_moving: bool = False) -> Replanned:
        """A new track of ``robot`` to ``goal`` (x, y) [m], taking over at ``t_s`` [s]; ``heading`` [rad] is the
        robot's yaw, used only when its track has no headings and it stands still at ``t_s`` (otherwise the track's
        heading where it stops is the start heading);
        ``goal_yaw`` [rad] or None the heading to end with (a final turn in place). When no timing from ``t_s``
        keeps it clear of the others, it switches later (``LATER_S``): it keeps to its current track up to then.
        Where its current track comes to rest within ``DRIVE_ON_M`` of the goal, it may also drive on to there and be
        planned on from there without a stop: that plan is kept when it arrives no later than the one from a smooth
        stop, or whenever it can be placed with ``keep_moving`` (goals streamed faster than a robot stops and starts:
        each re-plan's stop would keep it standing).

        Raises
        ------
        PlanningError
            No path from where the robot stops to the goal, or no timing keeps it clear of the others, from ``t_s``
            nor from any later switch while its current track still moves.
        """
        t_wall = time.perf_counter()
        on = self._drive_on(table, robot, goal, t_s, heading, goal_yaw)
        try:
            got = self._replan(table, robot, goal, t_s, heading, goal_yaw)
        except PlanningError as exc:
            if on is not None:
                return replace(on, seconds=time.perf_counter() - t_wall)
            if not isinstance(exc, _NoTiming):
                raise
            first = exc
        else:
            best = on if on is not None and (keep_moving or on.arrival_s <= got.arrival_s + 1e-9) else got
            return replace(best, seconds=time.perf_counter() - t_wall)
        dt = self.scn.sample_time
        old = table.tracks[robot]
        discs = [np.asarray(p, dtype=float)[:2] for n, p in table.stopped.items() if n != robot]
        for later in LATER_S:
            t = math.ceil((t_s + later) / dt - 1e-9) * dt
            if t - dt >= old.end:  # it stands at the end of its track by then: waiting there is the placement's
                break
            # its current track up to the later switch and the stop after it keep clear of the stopped robots
            stop = self._stop(old, t)
            ahead = np.vstack([old.samples(t_s, dt, int(round((t - t_s) / dt)) + 1), stop.xy])
            if discs and coordination.first_conflict(ahead, [c[None, :] for c in discs], self.separation) is not None:
                break
            try:
                got = self._replan(table, robot, goal, t, heading, goal_yaw)
            except _NoTiming:
                continue
            return replace(got, seconds=time.perf_counter() - t_wall, notes=got.notes + (
                f"switches {t - t_s:.1f} s later than asked, at {t:.2f} s, keeping to its current plan until then (from "
                f"{t_s:.2f} s no motion kept clear of the others)",))
        raise PlanningError(robot, f"{first.reason}, nor from a later switch along its current plan (up to "
                                   f"{max(LATER_S, default=0.0):g} s later)")

    def _drive_on(self, table: FleetTable, robot: str, goal, t_s: float, heading: Optional[float],
                  goal_yaw: Optional[float]) -> Optional[Replanned]:
        """The robot drives on along its current track to where it comes to rest (its destination, or a wait) within
        ``DRIVE_ON_M`` of the new ``goal``, and is planned on from there: no smooth stop first. None when its track
        has no such rest after ``t_s`` [s], the way there meets a robot (moving, or stopped), or nothing places the
        motion on from there."""
        old, dt = table.tracks[robot], self.scn.sample_time
        source = self._before_blend(robot, old, t_s)
        if source is not old:  # driven through a rest by an earlier goal, not there yet: found again where it was
            table, old = FleetTable({**table.tracks, robot: source}, dict(table.stopped)), source
        i0 = int(np.searchsorted(old.t, t_s - 1e-9))
        if i0 >= len(old.t) - 1 or abs(old.t[i0] - t_s) > 1e-6:  # standing at its end (or off the sample grid)
            return None
        still = np.all(old.xy[1:] == old.xy[:-1], axis=1)  # sample k and k + 1 at one place (a wait, a turn)
        rests = [k for k in range(i0 + 1, len(old.t)) if (k == len(old.t) - 1 or still[k]) and not still[k - 1]]
        near = [k for k in rests if math.dist(old.xy[k], goal) <= DRIVE_ON_M]
        if not near:
            return None
        k = near[0]
        yaw = old.yaw if old.yaw is not None else chord_headings(old.xy)
        # up to the rest, held there one sample: the new motion starts from rest, and a later goal finds the rest here
        # again (a repeated sample) rather than at the end of the new leg (legs streamed goals made piled up)
        idx = np.append(np.arange(i0, k + 1), k)
        lead = Track(np.append(old.t[i0:k + 1], old.t[k] + dt), old.xy[idx].copy(), np.asarray(yaw, dtype=float)[idx])
        # the way there was planned against the others; it must still keep clear of them (one may have been
        # planned again since) and of the stopped robots
        moving = FleetTable({n: tr for n, tr in table.tracks.items() if n not in table.stopped}, {})
        _, others = moving.trajectories(robot, t_s, dt, len(lead.t))
        discs = [np.asarray(p, dtype=float)[None, :2] for n, p in table.stopped.items() if n != robot]
        if coordination.first_conflict(lead.xy, others + discs, self.separation) is not None:
            return None
        try:
            got = self._replan(table, robot, goal, t_s, heading, goal_yaw, lead=lead)
        except PlanningError:
            return None
        x, y = lead.xy[-1]
        smooth = self._through_rest(robot, got, old, len(lead.t) - 2, t_s, others, discs)
        how = "through it without stopping" if smooth is not None else "on from there, coming to rest there"
        return replace(smooth or got, notes=(f"drives on to where its plan rests, ({x:.2f}, {y:.2f}) m, "
                                             f"{math.dist(lead.xy[-1], goal):.2f} m from the new goal, and {how} "
                                             "(no stop to re-plan)",) + got.notes)

    def _before_blend(self, name: str, track: Track, t_s: float) -> Track:
        """``track`` as it was before :meth:`_through_rest` drove it through a rest, where it is that blended track (or
        its tail) and ``t_s`` [s] comes before the blend starts (the two are the same up to there); else ``track``."""
        memo = self._blends.get(name)
        if memo is None:
            return track
        blended, unblended, t_a = memo
        n = len(track.t)
        if (t_s >= t_a - 1e-9 or n > len(blended.t) or track.t[-1] != blended.t[-1]
                or not np.array_equal(track.xy, blended.xy[-n:])):
            return track
        return unblended.since(float(track.t[0]))

    def _through_rest(self, name: str, got: Replanned, old: Track, rest: int, t_s: float, others: list,
                      discs: list) -> Optional[Replanned]:
        """``got`` (planned on from the rest at sample ``rest`` after ``t_s`` [s]) driven through that rest without
        stopping (:mod:`.blend`), where that keeps clear of the ``others`` (trajectories from ``t_s``) and the
        stopped robots' ``discs`` and within the wheel-speed and acceleration limits; None otherwise."""
        dt, cfg, robot = self.scn.sample_time, self.cfg, self.scn.robot
        new = got.track.since(t_s)
        if new.yaw is None or abs(new.t[0] - t_s) > 1e-6:
            return None
        before = heading_at(old, t_s - dt)
        start = old.position(t_s - dt)

        def accept(xy: np.ndarray, yaw: np.ndarray) -> bool:
            far = [np.vstack([o, np.repeat(o[-1:], max(len(xy) - len(o), 0), axis=0)]) for o in others]
            if coordination.first_conflict(xy, far + discs, self.separation) is not None:
                return False
            return wheel_speed_problem(np.vstack([start, xy]), np.concatenate([[yaw[0] if before is None else before],
                                                                                yaw]), t_s - dt, dt, robot) is None

        speed = self.scn.task(name).nominal_speed or self.scn.nominal_speed  # [m/s] the robot's own, if it has one
        reach = int(math.ceil(MAX_RAMP_FACTOR * ramp_time(cfg, speed) / dt))  # its ramps' samples, at most
        done = blend.through_rest(new.xy, new.yaw, rest, reach, dt, robot, cfg.max_wheel_acceleration * dt, accept)
        if done is None:
            return None
        xy, yaw, a = done
        track = old.then(Track(t_s + np.arange(len(xy)) * dt, xy, yaw))
        self._blends[name] = (track, got.track, t_s + a * dt)
        return replace(got, track=track, arrival_s=float(track.t[-1]))

    def _replan(self, table: FleetTable, robot: str, goal, t_s: float, heading: Optional[float],
                goal_yaw: Optional[float], lead: Optional[Track] = None) -> Replanned:
        """:meth:`replan` with the switch at ``t_s`` [s] only (raises :class:`_NoTiming` where no timing works);
        ``lead`` is the track from ``t_s`` to where the robot stands still before the new motion (default: a smooth
        stop along its current track)."""
        t_wall = time.perf_counter()
        scn, cfg, dt = self.scn, self.cfg, self.scn.sample_time
        old = table.tracks[robot]
        stop = lead if lead is not None else self._stop(old, t_s)
        p1, t1 = stop.xy[-1], float(stop.t[-1])
        goal = (float(goal[0]), float(goal[1]))
        notes: list = []
        # stopped robots: static discs (a disc the robot already touches cannot be planned around: left out)
        r = scn.robot.radius
        discs = [np.asarray(p, dtype=float)[:2] for n, p in table.stopped.items() if n != robot]
        keep = [c for c in discs if math.dist(c, p1) >= self.separation]
        model, obstacles = self.model, list(scn.obstacles)
        if keep:
            model = model.with_discs(np.asarray(keep), r + model.inflation, cfg.polygon_sides)
            obstacles += [Circle(center=(float(c[0]), float(c[1])), radius=r) for c in keep]
            notes.append(f"around {len(keep)} stopped robot(s)")
        task = RobotTask(name=robot, start=(float(p1[0]), float(p1[1])), goal=goal,
                         start_yaw=float(stop.yaw[-1]) if stop.yaw is not None else heading, goal_yaw=goal_yaw,
                         nominal_speed=scn.task(robot).nominal_speed)  # the robot's own speed, if it has one
        local = replace(scn, robots=(task,), obstacles=tuple(obstacles))
        first = self._first_choice(local, task, model, obstacles, notes)
        # the fleet coordinator that gives velocity-tuned motions their turns in place back (as in fleet planning)
        coord = TurningCoordinator([first], detour_builder(local, cfg, model), self.settings, None,
                                   lambda i, xy, yaw: tuned_with_turns(local, cfg, i, xy, yaw), smoother(local))
        horizon = len(first.solo_xy) + int(round(cfg.max_delay / dt)) + 1
        moving = FleetTable({n: tr for n, tr in table.tracks.items() if n not in table.stopped}, {})

        def others_at(t0: float, count: int) -> list:
            return moving.trajectories(robot, t0, dt, count)[1]

        others = others_at(t1, horizon)
        goals = np.array([o[-1] for o in others]) if others else np.zeros((0, 2))
        placed = coord.place(0, others, goals)
        if isinstance(placed, coordination.Placed) and cfg.steady_window > 0:  # behind a slower robot: about its
            # speed, not catching it up and braking in turn
            placed = steady_speeds.steadier(coord, 0, placed, others, int(round(cfg.steady_window / dt))) or placed
        if not isinstance(placed, coordination.Placed):
            # the restored start turn may delay the tuned motion into another robot: the turn first, then the
            # motion placed against the others from the turn's end on. Never without the turn: a robot that
            # drives off facing away from its path needs a heading jump the controller cannot follow
            turned = self._turn_first(first, local, task, model, others_at, t1, horizon)
            if isinstance(turned, coordination.Placed):
                placed = turned
                notes.append("its motion placed after its turn in place (waits and detours from the turn's end)")
        if not isinstance(placed, coordination.Placed):
            x, y = placed.station_xy
            raise _NoTiming(robot, f"no waiting, slowing down or detour keeps it clear of the other robots "
                                   f"(stuck near ({x:.2f}, {y:.2f}) m)")
        if placed.option.label != "first choice":
            notes.append(placed.option.label)
        if placed.waited:
            notes.append(f"waits {placed.waited * dt:.1f} s for others")
        _, others_now = moving.trajectories(robot, t_s, dt, len(stop.t) + 1)
        if len(stop.t) > 1 and coordination.first_conflict(stop.xy, others_now, self.separation) is not None:
            notes.append("its stopping distance comes within the separation of another robot")
        xy = np.vstack([stop.xy, placed.xy[1:]])
        # headings: the stop's (the old track's at the switch, then along it), then the placed motion's own (path
        # tangent, and the orientations of its turns in place)
        stop_yaw = stop.yaw if stop.yaw is not None else np.full(len(stop.t), heading if heading is not None
                                                                  else float(placed.yaw[0]))
        yaw = np.concatenate([stop_yaw, np.asarray(placed.yaw[1:], dtype=float)])
        new = Track(t_s + np.arange(len(xy)) * dt, xy, yaw)
        # never publish a reference the robot cannot follow: from the old track's last sample before the switch
        # on, the wheel speeds the controller will derive stay within the limit (no jump in position or heading)
        before = heading_at(old, t_s - dt)
        problem = wheel_speed_problem(np.vstack([old.position(t_s - dt), xy]),
                                      np.concatenate([[yaw[0] if before is None else before], yaw]),
                                      t_s - dt, dt, scn.robot)
        if problem:
            raise PlanningError(robot, problem)
        return Replanned(track=old.then(new), switch_s=t_s, arrival_s=float(new.t[-1]),
                         seconds=time.perf_counter() - t_wall, notes=tuple(notes))

    def in_the_way(self, table: FleetTable, robot: str, t0: float) -> list:
        """The moving robots whose tracks from ``t0`` [s] come within the separation of ``robot``'s track from ``t0``
        at some instant (exact between samples, each held at its track's end): those a changed track of ``robot``
        (a cancel's stop, which holds where it ends) now runs into."""
        dt = self.scn.sample_time
        names, others = table.trajectories(robot, t0, dt, 10 ** 9)
        tr = table.tracks[robot]
        mine = tr.samples(t0, dt, max(int(math.ceil((tr.end - t0) / dt - 1e-9)) + 1, 1))
        return [n for n, xy in zip(names, others) if n not in table.stopped
                and coordination.first_conflict(mine, [xy], self.separation) is not None]

    def affected(self, table: FleetTable, point, t0: float) -> list:
        """The moving robots whose tracks from ``t0`` [s] come within the separation of ``point`` (x, y) [m]."""
        return [n for n in table.tracks if n not in table.stopped
                and table.near(n, point, self.separation, t0, self.scn.sample_time)]


def switch_time(now: float, dt: float, lead: float) -> float:
    """The first sample time [s] at least ``lead`` [s] after ``now`` (on the grid of ``dt``)."""
    return math.ceil((now + lead) / dt - 1e-9) * dt


def default_goal(track: Optional[Track]):
    """Where a track ends (x, y) [m] (None without one)."""
    return None if track is None else tuple(track.xy[-1])
