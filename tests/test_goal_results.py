"""How each robot's last goal served ended (``bringup --serve``): the launcher's monitor reads the action status
(action_msgs/GoalStatusArray, the latest accepted goal counts), and ``metrics.json`` carries it per robot."""
from __future__ import annotations

from action_msgs.msg import GoalStatus, GoalStatusArray

from mrnav_sim.launch.metrics import add_goal_results
from mrnav_sim.model.scenario import load_scenario

from conftest import REPO


def _status(*goals):
    msg = GoalStatusArray()
    for sec, code in goals:
        g = GoalStatus()
        g.goal_info.stamp.sec = sec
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
        subscribed = {sub.topic_name for sub in monitor.subscriptions}
        assert {f"/robot{i}/navigate_to_pose/_action/status" for i in (1, 2, 3)} <= subscribed, subscribed
    finally:
        monitor.destroy_node()
    metrics = add_goal_results({"robots": [{"name": "robot1"}, {"name": "robot3"}]}, {"robot1": "canceled"})
    assert metrics["robots"] == [{"name": "robot1", "served_goal_result": "canceled"},
                                 {"name": "robot3", "served_goal_result": None}]
    assert add_goal_results({"robots": [{"name": "a"}]}, None)["robots"][0]["served_goal_result"] is None
