"""The live fleet's pure cores: goal checks, the fleet table, smooth stops, re-planning one robot, take-over.

No ROS. The paper scenario, planned once, is the running fleet.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.model.scenario import load_scenario

from mrnav_controller.control.session import State, TrackingSession, validate_plan
from mrnav_planner.config import PlannerConfig
from mrnav_planner.fleet.coordination import first_conflict
from mrnav_planner.live.fleet_table import FleetTable, Track, parked_track
from mrnav_planner.live.goal_check import goal_problem
from mrnav_planner.live.replan import LivePlanner, switch_time
from mrnav_planner.live.stopping import stop_along
from mrnav_planner.planner import PlanningError, plan

from conftest import CONFIG

DT = 0.1


@pytest.fixture(scope="module")
def fleet():
    scn = load_scenario(CONFIG / "paper_three_robots.yaml")
    p = plan(scn, seed=0)
    table = FleetTable({r.name: Track(r.reference.t, r.reference.xy) for r in p.robots})
    return scn, table, LivePlanner(scn, PlannerConfig(), seed=0)


def _speeds(track):
    return np.hypot(*np.diff(track.xy, axis=0).T) / DT


def test_goal_checks_name_the_reason(fleet):
    scn, table, _ = fleet
    parked = table.parked_at("robot1")
    assert goal_problem(scn, "robot1", (3.0, 2.0), parked) is None
    assert "inside obstacles[5] (a circle)" in goal_problem(scn, "robot1", (1.2, 1.5), parked)
    assert "outside the workspace" in goal_problem(scn, "robot1", (7.5, 2.0), parked)
    assert "from a wall" in goal_problem(scn, "robot1", (0.1, 2.0), parked)
    gx, gy = table.tracks["robot2"].xy[-1]
    assert "where robot robot2 stands parked or will park at the end of its plan" in goal_problem(scn, "robot1", (gx + 0.2, gy), parked)
    assert "no robot 'robot9'" in goal_problem(scn, "robot9", (3.0, 2.0), parked)


def test_track_holds_before_and_after_and_splices():
    tr = Track(np.array([1.0, 2.0, 3.0]), np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    assert np.allclose(tr.position(0.0), [0, 0]) and np.allclose(tr.position(9.0), [1, 1])
    assert np.allclose(tr.position(1.5), [0.5, 0.0])
    new = Track(np.array([2.0, 2.5]), np.array([[1.0, 0.0], [2.0, 0.0]]))
    both = tr.then(new)
    assert np.allclose(both.t, [1.0, 2.0, 2.5]) and np.allclose(both.xy[-1], [2.0, 0.0])
    table = FleetTable({"a": tr, "b": parked_track((5.0, 5.0), 0.0)}, {"b": (5.0, 5.0)})
    names, trajs = table.trajectories("a", 0.0, 0.5, 100)
    assert names == ["b"] and trajs[0].shape == (1, 2)  # a stopped robot: one sample, parked for ever
    assert switch_time(1.23, 0.1, 0.3) == pytest.approx(1.6)


def test_smooth_stop_keeps_position_speed_and_path(fleet):
    _, table, _ = fleet
    old = table.tracks["robot1"]
    t_s = 10.0
    stop = stop_along(old, t_s, DT, ramp_time=1.0)
    assert np.allclose(stop.xy[0], old.position(t_s))
    v = _speeds(stop)
    v0 = float(np.hypot(*old.velocity(t_s, DT)))
    assert v0 > 0.1 and abs(v[0] - v0) < 0.01  # no jump in speed at the switch
    assert v[-1] < 0.01 and np.all(np.diff(v) <= 1e-9)  # slows down monotonically to rest
    assert np.max(np.abs(np.diff(v))) / DT <= math.pi * v0 / 2.0 + 1e-6  # raised-cosine deceleration
    dense = old.samples(t_s, 0.01, 300)
    off = [np.min(np.hypot(*(dense - p).T)) for p in stop.xy]
    assert max(off) < 0.005  # along the current path
    parked = stop_along(parked_track((1.0, 1.0), 0.0), 5.0, DT, 1.0)
    assert len(parked.t) == 1 and np.allclose(parked.xy[0], [1.0, 1.0])


def test_replan_takes_over_smoothly_and_keeps_clear_of_the_others(fleet):
    scn, table, live = fleet
    t_s = 8.0
    got = live.replan(table, "robot1", (3.0, 2.0), t_s)
    old, new = table.tracks["robot1"], got.track
    before = new.t < t_s - 1e-9
    assert np.allclose(new.xy[before], old.xy[old.t < t_s - 1e-9])  # unchanged up to the switch
    assert np.allclose(new.xy[-1], (3.0, 2.0)) and got.arrival_s == pytest.approx(new.t[-1])
    assert np.ptp(np.diff(new.t[~before])) < 1e-9  # every T after the switch
    v = _speeds(Track(new.t[new.t >= t_s - DT - 1e-9], new.xy[new.t >= t_s - DT - 1e-9]))
    assert np.max(np.abs(np.diff(v))) / DT <= live.cfg.max_acceleration * 1.01 + 1e-6  # no jump in speed
    after = new.t >= t_s - 1e-9
    others = FleetTable(dict(table.tracks)).trajectories("robot1", t_s, DT, 5000)[1]
    assert first_conflict(new.xy[after], others, live.separation) is None
    assert got.seconds >= 0.0


def test_replan_goes_around_a_stopped_robot(fleet):
    scn, table, live = fleet
    old = table.tracks["robot1"]
    where = tuple(old.position(20.0))  # a robot stopped on robot1's path, ahead of it
    stopped = FleetTable({**table.tracks, "robot2": parked_track(where, 5.0)}, {"robot2": where})
    assert "robot1" in live.affected(stopped, where, 5.0)
    got = live.replan(stopped, "robot1", tuple(old.xy[-1]), 5.0)
    after = got.track.xy[got.track.t >= 5.0]
    assert np.min(np.hypot(*(after - np.asarray(where)).T)) >= live.separation - 1e-6
    assert np.allclose(after[-1], old.xy[-1])
    assert any("stopped" in n for n in got.notes)


def test_unreachable_goal_raises_planning_error(fleet):
    _, table, live = fleet
    with pytest.raises(PlanningError):
        live.replan(table, "robot1", (1.5, 1.5), 5.0)  # inside the circle at (1.2, 1.5)


class _Spy:
    """A controller that counts its resets (and commands zero)."""

    name = "spy"

    def __init__(self):
        self.resets = 0

    def reset(self):
        self.resets += 1

    def command(self, pose, ref_pose, ref_speeds, measured):
        return np.zeros(2), False


def test_session_takes_a_continuing_plan_over_without_reset():
    params = RobotParams()
    spy = _Spy()
    session = TrackingSession(params, DT, spy)
    t = np.arange(0, 5.01, DT)
    xy = np.column_stack([0.1 * t, np.zeros_like(t)])
    session.set_plan(validate_plan("map", "map", t, xy, np.zeros_like(t)))
    for k in range(10):
        session.update(k * DT, np.array([xy[k, 0], 0.0, 0.0]), np.zeros(2))
    resets = spy.resets
    # the same reference up to t = 1.5 s, then a turn away: a take-over (state kept)
    xy2 = xy.copy()
    xy2[15:, 1] = 0.05 * (t[15:] - t[15])
    logs = session.set_plan(validate_plan("map", "map", t, xy2, np.zeros_like(t)))
    assert spy.resets == resets and any("taken over" in text for _, text in logs)
    out = session.update(1.0, np.array([xy[10, 0], 0.0, 0.0]), np.zeros(2))
    assert out.state == State.TRACKING
    # a plan that differs already now: a fresh start (reset)
    xy3 = xy + np.array([0.0, 0.3])
    session.set_plan(validate_plan("map", "map", t, xy3, np.zeros_like(t)))
    assert spy.resets == resets + 1



def test_a_released_robot_is_planned_from_its_actual_pose_and_is_no_obstacle_any_more(fleet):
    """Stop, then release (a replacement controller): the table holds the robot where the simulator has it, with
    its heading, and a re-plan starts exactly there (turning on the spot first when it faces away)."""
    scn, table, live = fleet
    sub = FleetTable(dict(table.tracks), {})
    old = sub.tracks["robot2"]
    where = tuple(old.position(8.0))
    assert sub.stop("robot2", where, 8.0) is old
    assert sub.stopped == {"robot2": where}
    names, trajs = sub.trajectories("robot1", 8.0, DT, 100)
    assert trajs[names.index("robot2")].shape == (1, 2)  # a static obstacle while stopped
    # the robot was pushed 3 cm aside and turned while stopped: the release takes the true pose, not the plan's
    actual = np.array([where[0] + 0.03, where[1], math.pi])
    sub.release("robot2", actual, 20.0)
    assert "robot2" not in sub.stopped
    tr = sub.tracks["robot2"]
    assert np.allclose(tr.xy, [actual[:2]]) and tr.yaw[0] == pytest.approx(math.pi) and tr.t[0] == 20.0
    got = live.replan(sub, "robot2", tuple(old.xy[-1]), 20.5)
    new = got.track
    assert np.allclose(new.xy[new.t >= 20.0 - 1e-9][0], actual[:2])
    assert np.allclose(new.xy[-1], old.xy[-1])
    after = new.t >= 20.5 - 1e-9
    assert new.yaw[after][0] == pytest.approx(math.pi)  # it starts with the heading it has
    d = np.diff(new.xy[after], axis=0)
    k = int(np.argmax(np.hypot(*d.T) > 1e-9))  # the first move
    leave = math.atan2(d[k, 1], d[k, 0])
    assert abs(math.remainder(leave - new.yaw[after][k], 2 * math.pi)) <= live.cfg.turn_threshold + 0.05
    sub.tracks["robot2"] = new
    names, trajs = sub.trajectories("robot1", 20.0, DT, 100)
    assert len(trajs[names.index("robot2")]) > 1  # moving again: no longer a static disc


def test_a_robot_standing_inside_the_planners_inflation_is_still_planned(fleet):
    """A path keeps exactly radius + clearance from obstacles; the planner's own model is inflated a little more
    (margin, polygons), so a robot that stops on such a path can stand inside it, where the quarter-orbit search
    finds no free cell ("the start is enclosed", a refused preemption). It is planned from the free point beside
    it, and the reference from where it stands is exactly checked."""
    from mrnav_planner.path.clearance import exact_clearance

    scn, table, live = fleet
    centre, r = np.array([5.2, 4.1]), 0.3  # the circle obstacle of the paper scenario
    p = centre + (r + scn.safety_radius + 0.0015) * np.array([-1.0, 0.0])
    assert not live.model.points_free(p[None])[0]  # inside the planner's model, clear of the obstacle itself
    sub = FleetTable({**table.tracks, "robot2": parked_track(p, 5.0, 0.0)}, {})
    got = live.replan(sub, "robot2", (3.0, 2.0), 5.0)
    new = got.track
    after = new.xy[new.t >= 5.0 - 1e-9]
    assert np.allclose(after[0], p) and np.allclose(after[-1], (3.0, 2.0))
    assert exact_clearance(after, scn.workspace.bounds, scn.obstacles) >= scn.safety_radius - 1e-9
    assert any("inside the planner's inflated obstacles" in n for n in got.notes)


def test_a_replan_drives_at_the_robots_own_speed():
    from dataclasses import replace

    base = load_scenario(CONFIG / "paper_three_robots.yaml")
    scn = replace(base, robots=tuple(replace(r, nominal_speed=0.3) if r.name == "robot1" else r for r in base.robots))
    p = plan(scn, seed=0)
    table = FleetTable({r.name: Track(r.reference.t, r.reference.xy) for r in p.robots})
    live = LivePlanner(scn, PlannerConfig(), seed=0)
    got = live.replan(table, "robot1", (3.0, 2.0), 8.0)
    after = got.track.t >= 8.0 - 1e-9
    assert float(np.max(_speeds(Track(got.track.t[after], got.track.xy[after])))) == pytest.approx(0.3, rel=0.02)
    assert float(np.max(_speeds(table.tracks["robot2"]))) <= base.nominal_speed * (1 + 1e-6)  # the others' own


@pytest.mark.parametrize("y", [3.699, 3.7005])  # 0.1 mm farther than radius + clearance, 0.5 mm closer
def test_a_robot_stopped_along_an_obstacle_is_replanned_at_full_speed_with_a_turn(fleet, y):
    """robot2 stopped 0.2 m below the rectangle [2.0, 2.5] x [3.9, 4.9] (radius + clearance: inside the planner's
    slightly larger model) and sent back the way it came: the path from the free point beside it began with a hop of
    a few millimetres whose end was a cusp, driven at 0.012 m/s (arrival 279 s) or refused as unreachable."""
    from mrnav_planner.path.clearance import exact_clearance

    scn, table, live = fleet
    where = (2.199, y)
    tracks = FleetTable({**table.tracks, "robot2": parked_track(where, 5.0)})
    got = live.replan(tracks, "robot2", (1.0, 6.3), 5.0, heading=0.015)
    after = got.track.t >= 5.0 - 1e-9
    xy = got.track.xy[after]
    assert got.arrival_s < 45.0  # about 25 s of driving after a turn in place
    assert float(np.max(_speeds(Track(got.track.t[after], xy)))) == pytest.approx(scn.nominal_speed, rel=0.02)
    assert any("turns in place at the start" in n for n in got.notes)
    start_clear = exact_clearance(np.asarray([where]), scn.workspace.bounds, list(scn.obstacles))
    assert exact_clearance(xy, scn.workspace.bounds, list(scn.obstacles)) >= \
        min(scn.safety_radius, start_clear) - 1e-9


def test_a_robot_in_the_others_way_switches_later_along_its_current_plan():
    # config/doorway_swaps.yaml, w5 sent to (6, 1) while it drives towards the door (at 35 s): stopped where it is asked, it
    # would stand where the others are about to pass (no timing from there keeps clear of them). It keeps to its
    # current plan a few seconds longer and switches then; the goal is not refused.
    from mrnav_planner.live import replan as live_replan

    scn = load_scenario(CONFIG / "doorway_swaps.yaml")
    p = plan(scn)
    table = FleetTable({r.name: Track(r.reference.t, r.reference.xy, r.reference.yaw) for r in p.robots})
    live = LivePlanner(scn, PlannerConfig())
    asked = None
    for t_s in np.arange(30.0, 50.0, 1.0):  # (a switch from which nothing works: the test shows something)
        try:
            live._replan(table, "w5", (6.0, 1.0), float(t_s), None, None)
        except live_replan._NoTiming:
            asked = float(t_s)
            break
    assert asked is not None, "every switch time worked: nothing to switch later from"
    got = live.replan(table, "w5", (6.0, 1.0), asked)
    assert got.switch_s > asked and any("later than asked" in n for n in got.notes), got.notes
    old, new = table.tracks["w5"], got.track
    kept = new.t < got.switch_s - 1e-9
    assert np.allclose(new.xy[kept], old.samples(float(new.t[0]), DT, int(kept.sum())))  # its plan up to the switch
    assert np.allclose(new.xy[-1], (6.0, 1.0))
    after = new.t >= asked - 1e-9
    others = FleetTable(dict(table.tracks)).trajectories("w5", asked, DT, 5000)[1]
    assert first_conflict(new.xy[after], others, live.separation) is None
    # with no later switch allowed the goal is refused, saying so
    live_replan.LATER_S, saved = (), live_replan.LATER_S
    try:
        with pytest.raises(PlanningError, match="nor from a later switch"):
            live.replan(table, "w5", (6.0, 1.0), asked)
    finally:
        live_replan.LATER_S = saved


def test_a_canceled_robot_that_holds_on_anothers_way_is_found_in_its_way_and_that_one_planned_around_it():
    """A cancel stops a robot where it is and holds it there; the others were planned against its motion to its
    goal. ``in_the_way`` finds the robots its stop now runs into (here the slow robot crossing its line later), and
    that robot, planned again, keeps clear of the stop at every instant (before: the goal server re-planned no one,
    and the crossing robot drove into the canceled one)."""
    from mrnav_sim.model.scenario import parse_scenario

    scn = parse_scenario({"name": "cancel-crossing", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 6.0, "ymax": 3.0},
                          "nominal_speed": 0.2,
                          "robots": [{"name": "ra", "start": [0.5, 1.5], "goal": [5.5, 1.5]},
                                     {"name": "rb", "start": [3.0, 0.4], "goal": [3.0, 2.6], "nominal_speed": 0.05}]})
    p = plan(scn, seed=0)
    table = FleetTable({r.name: Track(r.reference.t, r.reference.xy, r.reference.yaw) for r in p.robots})
    live = LivePlanner(scn, PlannerConfig(), seed=0)
    ra = table.tracks["ra"]
    t_s = float(ra.t[int(np.argmin(np.abs(ra.xy[:, 0] - 2.9)))])  # ra about to cross rb's line
    assert live.in_the_way(table, "ra", t_s) == []  # the fleet plan keeps them apart
    table.tracks["ra"] = live.stop(table, "ra", t_s)
    assert abs(table.tracks["ra"].xy[-1][0] - 3.0) < 0.35  # it holds on rb's line
    assert live.in_the_way(table, "ra", t_s) == ["rb"]
    got = live.replan(table, "rb", tuple(p.robot("rb").reference.xy[-1]), t_s)
    table.tracks["rb"] = got.track
    assert live.in_the_way(table, "ra", t_s) == [] and live.in_the_way(table, "rb", t_s) == []
    after = got.track.t >= t_s - 1e-9
    held = table.trajectories("rb", t_s, DT, 5000)[1]
    assert first_conflict(got.track.xy[after], held, live.separation) is None


@pytest.mark.parametrize("gap", [1e-8, 5e-4])
def test_a_goal_a_hair_from_where_the_robot_stops_holds_it_there_without_a_turn(fleet, gap):
    """A goal 10 nm (or half a millimetre) from where the robot stops: it turned in place for about 4 s to face a path
    of that length. Now it holds where it stops (heading kept), and turns only to a goal yaw it is given."""
    scn, table, live = fleet
    t_s = 8.0
    tr = table.tracks["robot1"]
    chords = np.arctan2(*np.diff(tr.xy, axis=0).T[::-1])
    table = FleetTable({**table.tracks, "robot1": Track(tr.t, tr.xy, np.append(chords, chords[-1]))})
    stop = stop_along(table.tracks["robot1"], t_s, DT, live.cfg.ramp_time,
                      max_acceleration=live.cfg.max_acceleration, robot=scn.robot)
    here, heading = stop.xy[-1], float(stop.yaw[-1])
    side = heading + 0.5 * math.pi  # across its heading: facing the goal would need a quarter turn
    goal = (float(here[0] + gap * math.cos(side)), float(here[1] + gap * math.sin(side)))
    got = live.replan(table, "robot1", goal, t_s)
    after = got.track.t >= stop.t[-1] - 1e-9
    assert np.allclose(got.track.xy[after], here, atol=1e-12)
    assert np.allclose(got.track.yaw[after], heading)
    assert got.arrival_s <= stop.t[-1] + DT + 1e-9
    turned = live.replan(table, "robot1", goal, t_s, goal_yaw=heading + 1.0)  # with a goal yaw: the turn to it
    yaw = turned.track.yaw[turned.track.t >= stop.t[-1] - 1e-9]
    assert abs(math.remainder(yaw[-1] - heading - 1.0, 2 * math.pi)) < 1e-6
    assert np.allclose(turned.track.xy[turned.track.t >= stop.t[-1] - 1e-9], here, atol=1e-12)


def test_streamed_goals_keep_the_robot_driving_on_along_its_plan(fleet):
    """Goals every half second, each 1 cm on from the last (a followed target): every re-plan started with a smooth
    stop, and the robot hardly moved (0.25 m in 20 s). With ``keep_moving`` it drives on along its plan to where it
    rests near the goal and on from there: as far as with the first goal alone, and each later goal is planned from
    that same rest (the 1 cm legs do not pile up)."""
    scn, table, live = fleet
    tr = table.tracks["robot1"]
    chords = np.arctan2(*np.diff(tr.xy, axis=0).T[::-1])
    start = FleetTable({**table.tracks, "robot1": Track(tr.t, tr.xy, np.append(chords, chords[-1]))})

    def streamed(keep_moving, goals=12, step=np.array([0.01, 0.0])):
        tab = FleetTable(dict(start.tracks))
        goal, now, driven, notes = np.array([5.0, 0.6]), 5.0, [], []
        for k in range(goals):
            got = live.replan(tab, "robot1", tuple(goal), switch_time(now, DT, 0.3), keep_moving=keep_moving and k > 0)
            tab.tracks["robot1"] = got.track
            driven.extend(got.track.position(t) for t in now + DT * np.arange(5))
            notes.append(got.notes)
            now, goal = now + 0.5, goal + step
        return got, np.sum(np.hypot(*np.diff(np.array(driven), axis=0).T)), notes

    alone, alone_m, _ = streamed(False, goals=1)
    alone_m = float(np.sum(np.hypot(*np.diff([alone.track.position(t) for t in np.arange(5.0, 11.0, DT)], axis=0).T)))
    stopping, stopping_m, _ = streamed(False)
    moving, moving_m, notes = streamed(True)
    assert stopping_m < 0.5 * alone_m, (stopping_m, alone_m)
    assert moving_m == pytest.approx(alone_m, abs=0.01), (moving_m, alone_m)
    assert np.allclose(moving.track.xy[-1], (5.11, 0.6)) and moving.arrival_s < stopping.arrival_s
    assert all(n and n[0].startswith("drives on to where its plan rests, (5.00, 0.60) m") for n in notes[1:]), notes
    # a target moving on ahead of it (along its heading where it arrives): driven through that rest at speed
    way = float(alone.track.yaw[-1])
    ahead, _, notes = streamed(True, step=0.01 * np.array([math.cos(way), math.sin(way)]))
    assert all("through it without stopping" in n[0] for n in notes[2:]), notes
    tail = ahead.track.t >= alone.arrival_s - 5.0
    v = np.hypot(*np.diff(ahead.track.xy[tail], axis=0).T) / DT
    slow = int(np.argmax(v < 0.1))  # from the first slow sample on it only slows down to the goal: no rest and restart
    assert slow > 0 and np.all(np.diff(v[slow:]) <= 1e-9), v
    first = FleetTable(dict(start.tracks))
    first.tracks["robot1"] = alone.track  # a single goal 0.3 m off: driving on (and turning there) arrives later
    got = live.replan(first, "robot1", (5.0, 0.9), switch_time(5.5, DT, 0.3))
    assert not any(n.startswith("drives on") for n in got.notes), got.notes
    on = live.replan(first, "robot1", (5.0, 0.9), switch_time(5.5, DT, 0.3), keep_moving=True)
    assert on.notes[0].startswith("drives on") and on.arrival_s > got.arrival_s
    blocked = FleetTable(dict(first.tracks), {"robot2": (4.6, 0.75)})  # a robot stopped beside the rest
    blocked.tracks["robot2"] = parked_track((4.6, 0.75), 0.0)
    got = live.replan(blocked, "robot1", (5.0, 0.9), switch_time(5.5, DT, 0.3), keep_moving=True)
    assert not any(n.startswith("drives on") for n in got.notes), got.notes
