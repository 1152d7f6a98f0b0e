"""How each robot's last goal served ended (``bringup --serve``): the launcher's monitor reads the action status
(action_msgs/GoalStatusArray, the latest accepted goal counts), and ``metrics.json`` carries it per robot."""
from __future__ import annotations

import math

from action_msgs.msg import GoalStatus, GoalStatusArray

from mrnav_sim.launch.metrics import add_goal_results
from mrnav_sim.model.scenario import load_scenario

from conftest import REPO


def _status(*goals):
    msg = GoalStatusArray()
    for goal in goals:
        sec, code, uuid = goal if len(goal) == 3 else (*goal, len(msg.status_list) + 100 * goal[0])
        g = GoalStatus()
        g.goal_info.stamp.sec = sec
        g.goal_info.goal_id.uuid = [uuid % 256] + [0] * 15
        g.status = code
        msg.status_list.append(g)
    return msg


def test_the_latest_goal_of_the_action_status_is_the_robots_result(rclpy_context):
    from mrnav_sim.launch.mission_monitor import MissionMonitor

    monitor = MissionMonitor(load_scenario(REPO / "config" / "paper_three_robots.yaml"), context=rclpy_context,
                             goal_results=True)
    try:
        # the status array holds recent goals in any order: the one accepted last decides
        monitor._on_goal_status("robot1", _status((30, GoalStatus.STATUS_CANCELED), (12, GoalStatus.STATUS_SUCCEEDED)))
        monitor._on_goal_status("robot2", _status((5, GoalStatus.STATUS_ABORTED), (9, GoalStatus.STATUS_SUCCEEDED)))
        monitor._on_goal_status("robot3", _status())  # no goal yet: nothing known
        assert monitor.goal_results == {"robot1": "canceled", "robot2": "succeeded"}
        # two goals accepted while simulated time stood still share a stamp: the one seen first is the older (the
        # first preempted, the second reached read "aborted"), also when the second is first seen beside it
        monitor._on_goal_status("robot3", _status((7, GoalStatus.STATUS_EXECUTING, 1)))
        monitor._on_goal_status("robot3", _status((7, GoalStatus.STATUS_SUCCEEDED, 2),
                                                  (7, GoalStatus.STATUS_ABORTED, 1)))
        assert monitor.goal_results["robot3"] == "succeeded"
        monitor._on_goal_status("robot2", _status((20, GoalStatus.STATUS_ABORTED, 3),
                                                  (20, GoalStatus.STATUS_SUCCEEDED, 4)))
        assert monitor.goal_results["robot2"] == "succeeded"
        del monitor.goal_results["robot3"]
        subscribed = {sub.topic_name for sub in monitor.subscriptions}
        assert {f"/robot{i}/navigate_to_pose/_action/status" for i in (1, 2, 3)} <= subscribed, subscribed
    finally:
        monitor.destroy_node()
    metrics = add_goal_results({"robots": [{"name": "robot1"}, {"name": "robot3"}]}, {"robot1": "canceled"})
    assert metrics["robots"] == [{"name": "robot1", "served_goal_result": "canceled"},
                                 {"name": "robot3", "served_goal_result": None}]
    assert add_goal_results({"robots": [{"name": "a"}]}, None)["robots"][0]["served_goal_result"] is None


def test_a_refused_goal_counts_as_rejected_one_given_up_as_aborted(rclpy_context):
    """Both end in the action state ABORTED; the monitor asks the action for the result and tells them apart by
    its code (REJECTED: refused after acceptance, the way mrnav's goal server refuses a goal in an obstacle)."""
    import time

    from rclpy.action import ActionClient, ActionServer
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from mrnav_msgs.action import NavigateToPose
    from mrnav_sim.launch.mission_monitor import MissionMonitor

    codes = {"robot1": NavigateToPose.Result.REJECTED, "robot2": NavigateToPose.Result.ABORTED,
             "robot3": NavigateToPose.Result.REACHED}
    server_node = Node("fake_goal_server", context=rclpy_context)

    def execute(handle, code):
        result = NavigateToPose.Result()
        result.code = code
        handle.succeed() if code == NavigateToPose.Result.REACHED else handle.abort()
        return result

    servers = [ActionServer(server_node, NavigateToPose, f"/{n}/navigate_to_pose",
                            lambda h, c=c: execute(h, c)) for n, c in codes.items()]
    monitor = MissionMonitor(load_scenario(REPO / "config" / "paper_three_robots.yaml"), context=rclpy_context,
                             goal_results=True)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(server_node)
    ex.add_node(monitor)
    clients = {n: ActionClient(server_node, NavigateToPose, f"/{n}/navigate_to_pose") for n in codes}
    try:
        deadline = time.monotonic() + 60.0  # a hang guard, not a timing assertion
        while not all(c.server_is_ready() for c in clients.values()) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        for c in clients.values():
            c.send_goal_async(NavigateToPose.Goal())
        want = {"robot1": "rejected", "robot2": "aborted", "robot3": "succeeded"}
        while monitor.goal_results != want and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert monitor.goal_results == want
        # the result is asked for once per goal: later status messages of the same goal keep the answer
        monitor._on_goal_status("robot1", _status_of(monitor, "robot1", GoalStatus.STATUS_ABORTED))
        assert monitor.goal_results["robot1"] == "rejected"
    finally:
        ex.shutdown()
        for s in servers:
            s.destroy()
        for c in clients.values():
            c.destroy()
        monitor.destroy_node()
        server_node.destroy_node()


def _status_of(monitor, robot, code):
    """A status array with the robot's latest goal (by its uuid) in state ``code``."""
    msg = _status((1000, code))
    msg.status_list[0].goal_info.goal_id.uuid = list(monitor._latest_goal[robot])
    return msg


def test_a_plan_after_the_last_action_goal_ended_supersedes_its_result(rclpy_context):
    """A goal through /<robot>/goal_pose has no action status: the plan it brings, after the action goal ended,
    says the action's result is no longer how the robot's run ended (a refused goal, then a goal_pose that was
    reached, read "aborted" and "not reached")."""
    from nav_msgs.msg import Path

    from mrnav_sim.launch.mission_monitor import MissionMonitor

    monitor = MissionMonitor(load_scenario(REPO / "config" / "paper_three_robots.yaml"), context=rclpy_context,
                             goal_results=True)
    try:
        # robot1: its goal's plan came while it drove (before the end): its result stands
        monitor._on_goal_status("robot1", _status((5, GoalStatus.STATUS_EXECUTING)))
        monitor._on_plan("robot1", Path())
        monitor._on_goal_status("robot1", _status((5, GoalStatus.STATUS_SUCCEEDED)))
        # robot2: its goal ended, then another plan came (a goal_pose goal)
        monitor._on_goal_status("robot2", _status((5, GoalStatus.STATUS_ABORTED)))
        monitor._on_plan("robot2", Path())
        # robot3: a plan, then a newer action goal that ended: the newer goal's result stands
        monitor._on_goal_status("robot3", _status((5, GoalStatus.STATUS_SUCCEEDED)))
        monitor._on_plan("robot3", Path())
        newer = _status((9, GoalStatus.STATUS_CANCELED))
        newer.status_list[0].goal_info.goal_id.uuid = [7] * 16
        monitor._on_goal_status("robot3", newer)
        assert monitor.served_results() == {"robot1": "succeeded", "robot2": "superseded", "robot3": "canceled"}
        assert monitor.goal_results["robot2"] == "aborted"  # what the action said is kept
    finally:
        monitor.destroy_node()


def test_a_goal_whose_planning_raises_ends_aborted_naming_the_error():
    """The goal server logs an unexpected error of a request and goes on serving; the goal was left pending, and its
    client (``mrnav-goal``, which waits for the result without a limit) waited for ever."""
    import math

    from mrnav_msgs.action import NavigateToPose
    from mrnav_planner.goal_server import GoalServer, _Goal

    class Logger:
        def __init__(self):
            self.lines = []

        def error(self, text):
            self.lines.append(text)

        info = warning = error

    class Node:
        logger = Logger()

        def get_logger(self):
            return self.logger

    server = GoalServer.__new__(GoalServer)  # its request loop only: no ROS entities
    server.node, server.sim, server.active, server.pose = Node(), None, {}, {}
    server.queue, server._in_tick, server._we_paused, server._pause_asked = [], False, False, None
    server.planning_seconds, server.odom_t = [], {}
    server.dt = 0.1

    def boom(item, t_s):
        raise ValueError("a NaN in the coordinator")

    server._serve_goal = boom
    g = _Goal("robot1", (3.0, 2.0), None)
    server._request(("goal", "robot1", g))
    assert g.future.done(), "the goal was left pending"
    res = g.future.result()
    assert res.code == NavigateToPose.Result.ABORTED and math.isnan(res.final_position_error)
    assert res.reason == "planning the goal failed: ValueError('a NaN in the coordinator')", res.reason
    assert "goal request for robot1 failed: ValueError('a NaN in the coordinator')" in Node.logger.lines[0]


def test_the_same_goal_sent_again_keeps_the_robots_plan():
    """A goal sent twice (a second click in RViz, a fleet manager's resend) ended the first as preempted and planned
    again from a smooth stop: the robot slowed from 0.15 to 0.008 m/s and drove on. Now the plan stays; the first
    goal still ends as preempted, and the second has its arrival. A goal elsewhere, or with another yaw, is planned."""
    from mrnav_msgs.action import NavigateToPose
    from mrnav_planner.goal_server import GoalServer, _Goal

    class Live:
        calls = []

        def replan(self, table, name, goal, t_s, heading, goal_yaw, keep_moving=False):
            Live.calls.append(goal)
            raise RuntimeError("planned again")

    server = GoalServer.__new__(GoalServer)
    server.node, server.sim, server.pose, server.odom_t, server.live, server.table = _QuietNode(), None, {}, {}, Live(), None
    server._check = lambda name, frame, xy, orientation=None: None
    old = _Goal("robot1", (1.0, 6.0), None, switch_s=101.7, arrival_s=134.9)
    server.active = {"robot1": old}
    again = _Goal("robot1", (1.0, 6.0), None)
    server._serve_goal(("goal", "robot1", again), 108.3)
    assert Live.calls == [] and server.active["robot1"] is again and again.arrival_s == 134.9
    assert old.future.result().code == NavigateToPose.Result.ABORTED
    assert old.future.result().reason == "preempted by a newer goal"
    for other in (_Goal("robot1", (1.0, 6.01), None), _Goal("robot1", (1.0, 6.0), 1.57)):
        try:
            server._serve_goal(("goal", "robot1", other), 109.0)
        except RuntimeError:
            pass
    assert Live.calls == [(1.0, 6.01), (1.0, 6.0)]


def test_a_goal_canceled_then_replaced_at_once_ends_canceled():
    """A cancel and, at once, a newer goal for the same robot: the cancel is queued when the queue is next served,
    behind the newer goal, which ended the canceled goal as ABORTED ("preempted"). Its client asked to cancel it: it
    ends CANCELED; a goal replaced without a cancel still ends ABORTED."""
    from types import SimpleNamespace

    from mrnav_msgs.action import NavigateToPose
    from mrnav_planner.goal_server import GoalServer, _Goal

    class Live:
        def replan(self, table, name, goal, t_s, heading, goal_yaw, keep_moving=False):
            return SimpleNamespace(switch_s=t_s, arrival_s=t_s + 20.0, seconds=0.01, track=None, notes=[])

    server = GoalServer.__new__(GoalServer)
    server.node, server.sim, server.pose, server.odom_t, server.live, server.table = _QuietNode(), None, {}, {}, Live(), None
    server.planning_seconds, server._yaw = [], lambda name: 0.0
    server._check = lambda name, frame, xy, orientation=None: None
    server._publish = server._feedback = lambda *a: None
    canceled = _Goal("robot1", (1.0, 6.0), None, handle=SimpleNamespace(is_cancel_requested=True))
    server.active = {"robot1": canceled}
    newer = _Goal("robot1", (3.0, 2.0), None)
    server._serve_goal(("goal", "robot1", newer), 10.0)
    assert server.active["robot1"] is newer
    res = canceled.future.result()
    assert res.code == NavigateToPose.Result.CANCELED, res.reason
    assert res.reason == "canceled by the client; a newer goal came before its stop began"
    server._serve_goal(("goal", "robot1", _Goal("robot1", (4.0, 2.0), None)), 11.0)
    assert newer.future.result().code == NavigateToPose.Result.ABORTED
    assert newer.future.result().reason == "preempted by a newer goal"


def test_a_goal_sent_just_after_another_robots_cancel_is_checked_against_where_that_one_stops():
    """robot3's goal at (5, 5) is canceled, and at once robot2 is sent to (5, 5): its goal was checked on arrival,
    before the cancel was served at the next tick, and refused "where robot robot3 ... will park". Now the cancel
    is served first and the goal checked against where robot3 stops; a goal at that stop is still refused."""
    from types import SimpleNamespace

    import numpy as np

    from mrnav_msgs.action import NavigateToPose
    from mrnav_planner.goal_server import GoalServer, _Goal
    from mrnav_planner.live.fleet_table import FleetTable, Track, parked_track

    stop_at = (3.0, 5.0)

    class Live:
        def stop(self, table, name, t_s):
            return Track(np.array([t_s, t_s + 2.0]), np.array([[2.0, 5.0], stop_at]))

        def in_the_way(self, table, name, t_s):
            return []

        def replan(self, table, name, goal, t_s, heading, goal_yaw, keep_moving=False):
            return SimpleNamespace(switch_s=t_s, arrival_s=t_s + 20.0, seconds=0.01, track=None, notes=[])

    def served(goal_xy):
        server = GoalServer.__new__(GoalServer)
        server.node, server.sim, server.pose, server.odom_t = _QuietNode(), None, {}, {}
        server.scn = load_scenario(REPO / "config" / "paper_three_robots.yaml")
        server.dt, server.live, server.stopped_why, server.planning_seconds = 0.1, Live(), {}, []
        server.queue, server._in_tick, server._we_paused, server._pause_asked = [], False, False, None
        server.table = FleetTable({"robot1": parked_track((0.5, 0.5), 0.0), "robot2": parked_track((1.0, 3.0), 0.0),
                                   "robot3": Track(np.array([0.0, 30.0]), np.array([[1.0, 5.0], [5.0, 5.0]]))})
        server._yaw = lambda name: 0.0
        server._feedback = lambda *a: None
        server._publish = lambda name, track, note: server.table.tracks.__setitem__(name, track)
        canceled = _Goal("robot3", (5.0, 5.0), None, handle=SimpleNamespace(is_cancel_requested=True))
        server.active = {"robot3": canceled}
        g = _Goal("robot2", goal_xy, None)
        problem = server._check("robot2", "map", g.xy)  # on arrival (the action's execute)
        if problem is None:
            server._request(("goal", "robot2", g))
        return problem, g, canceled

    problem, g, canceled = served((5.0, 5.0))
    assert problem is None and not g.future.done(), problem or g.future.result().reason
    assert math.isfinite(canceled.stop_end_s)  # the cancel was served, and first
    problem, g, _ = served(stop_at)  # where robot3 stops: refused once its stop is planned
    assert problem is None and g.future.result().code == NavigateToPose.Result.REJECTED
    assert "where robot robot3 stands parked or will park" in g.future.result().reason


def test_a_goal_soon_after_the_robots_last_one_is_planned_to_keep_it_moving():
    """Goals streamed (accepted within STREAMED_S of simulated time of the robot's previous one) are planned with
    keep_moving: the robot drives on along its plan rather than stopping at every goal; a goal after a pause, or a
    robot's first, is planned from a smooth stop where that arrives sooner."""
    from types import SimpleNamespace

    from mrnav_planner.goal_server import STREAMED_S, GoalServer, _Goal

    class Live:
        calls = []

        def replan(self, table, name, goal, t_s, heading, goal_yaw, keep_moving=False):
            Live.calls.append(keep_moving)
            return SimpleNamespace(switch_s=t_s, arrival_s=t_s + 20.0, seconds=0.01, track=None, notes=[])

    server = GoalServer.__new__(GoalServer)
    server.node, server.sim, server.pose, server.odom_t, server.live, server.table = _QuietNode(), None, {}, {}, Live(), None
    server.planning_seconds, server._yaw, server.active = [], lambda name: 0.0, {}
    server._check = lambda name, frame, xy, orientation=None: None
    server._publish = server._feedback = lambda *a: None
    for k, at in enumerate((10.0, 10.5, 11.0, 11.0 + STREAMED_S + 0.1)):
        server._serve_goal(("goal", "robot1", _Goal("robot1", (1.0 + k, 2.0), None, accepted_sim=at)), at + 0.3)
    assert Live.calls == [False, True, True, False]


class _QuietNode:
    """A goal server's node that logs nothing (its request handling only)."""

    def get_logger(self):
        return self

    def info(self, text):
        pass

    warning = info
