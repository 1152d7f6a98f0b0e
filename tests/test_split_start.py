"""The start handshake of a graph split over hosts, in one process: two launchers' monitors on one domain.

The observing launcher says on the latched ``/mrnav/launcher_ready`` that it has every plan, and the simulator's
launcher counts it; a launcher whose participant was not given a latched plan subscribes it anew and gets it.
An observer taking the step records in batches (``/mrnav/fleet_steps``) counts as subscribed to them.
"""
from __future__ import annotations

from pathlib import Path

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from nav_msgs.msg import Path as PathMsg
from geometry_msgs.msg import PoseStamped

from mrnav_sim.launch.mission_monitor import MissionMonitor
from mrnav_sim.model.scenario import load_scenario
from mrnav_sim.ros import topics

from rosutil import spin_until

ROOT = Path(__file__).resolve().parents[1]


def _plan(x: float) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = topics.MAP_FRAME
    pose = PoseStamped()
    pose.header.frame_id = topics.MAP_FRAME
    pose.pose.position.x = x
    pose.pose.orientation.w = 1.0
    msg.poses.append(pose)
    return msg


def test_observer_announces_ready_and_plans_come_again_to_a_new_reader(rclpy_context):
    scn = load_scenario(ROOT / "config" / "paper_three_robots.yaml")
    sim_side = MissionMonitor(scn, context=rclpy_context)
    observer = MissionMonitor(scn, context=rclpy_context, batched_steps=True)
    planner = Node("fake_planner", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    for node in (sim_side, observer, planner):
        ex.add_node(node)
    try:
        spin_until(ex, lambda: sim_side.launchers() == 2, 20, "both launchers on the graph")
        spin_until(ex, lambda: sim_side.unmatched_observers() == 0, 20, "both launchers subscribed to the records")
        assert sim_side.count_subscribers(topics.FLEET_STEPS) == 1  # the observer's, in batches
        assert sim_side.ready_launchers == set()
        observer.announce_ready("host-b:42")
        spin_until(ex, lambda: sim_side.ready_launchers == {"host-b:42"}, 20, "the announcement")

        name = scn.robot_names[0]
        pub = planner.create_publisher(PathMsg, f"/{name}/{topics.PLAN}", topics.LATCHED)
        pub.publish(_plan(1.5))
        spin_until(ex, lambda: name in observer.plans, 20, "the latched plan")
        del observer.plans[name]  # as if this participant had never been given it
        observer.resubscribe_plans([name])
        spin_until(ex, lambda: name in observer.plans, 20, "the latched plan, to the new reader")
        assert observer.plans[name].poses[0].pose.position.x == 1.5
        assert len(observer._plan_subs) == len(scn.robot_names)
    finally:
        ex.shutdown()
        for node in (sim_side, observer, planner):
            node.destroy_node()


def test_a_ready_launcher_names_the_robots_whose_controllers_it_runs():
    # The simulator's launcher starts the time once the ready launchers run every robot's controllers (a
    # launcher's controllers can be seen ready before the launcher itself is).
    from mrnav_sim.launch.mission_monitor import announced_robots, ready_ident

    a, b, c = ready_ident("host-a:1", ["robot1"]), ready_ident("host-b:2", ["robot2", "robot3"]), ready_ident("h:3", [])
    assert announced_robots([a]) == {"robot1"}
    assert announced_robots([a, b, c]) == {"robot1", "robot2", "robot3"}
    assert announced_robots([c, "host-d:4"]) == set()  # none, and an id of an earlier launcher without the part
