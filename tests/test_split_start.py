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
        sim_side.announce_ready("host-a:7")  # a simulator's launcher says so too; no one counts its own word
        spin_until(ex, lambda: observer.ready_launchers == {"host-a:7"}, 20, "the other announcement")
        assert sim_side.ready_launchers == {"host-b:42"}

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


def test_launchers_of_other_interfaces_are_named():
    """A host with another mrnav_msgs (a field added on one side) exchanges none of those messages: the graph
    stood still at t = 0.2 s with nothing said. The ready words carry the interfaces' digest; the odd ones out are
    named."""
    from mrnav_sim.launch.mission_monitor import announced_robots, other_interfaces, ready_ident
    from mrnav_sim.ros.interface_digest import interface_digest

    mine = interface_digest()
    assert len(mine) == 12 and int(mine, 16) >= 0
    same, other = ready_ident("host-a:1", ["robot1"]), ready_ident("host-b:2", ["robot2"], interfaces="0123456789ab")
    assert f"interfaces={mine}" in same and announced_robots([same, other]) == {"robot1", "robot2"}
    assert other_interfaces([same], mine) == []
    assert other_interfaces([other, same, "host-c:3 robots=robot3"], mine) == [
        "host-b:2 (interfaces 0123456789ab)", "host-c:3 (interfaces of an mrnav without the digest)"]


def test_the_digest_follows_the_fields_of_the_messages(monkeypatch):
    from mrnav_sim.ros import interface_digest as digest

    before = digest.interface_digest()
    types = digest._types()

    class Changed:  # one message with one field more, as an older or newer mrnav_msgs would have it
        __module__, __name__ = types[0].__module__, types[0].__name__

        @staticmethod
        def get_fields_and_field_types():
            return {**types[0].get_fields_and_field_types(), "extra": "double"}

    monkeypatch.setattr(digest, "_types", lambda: [Changed, *types[1:]])
    digest.interface_digest.cache_clear()
    try:
        assert digest.interface_digest() != before
    finally:
        digest.interface_digest.cache_clear()


def test_a_robot_whose_controller_two_launchers_run_is_named():
    """A third launcher with --robots robot1 beside one that runs all three: both commanded robot1, the simulator
    took the first command of each step, and the third launcher reported a run its controller never drove."""
    from mrnav_sim.launch.mission_monitor import doubled_robots, ready_ident

    all3 = ready_ident("host-b:2", ["robot1", "robot2", "robot3"], interfaces="x")
    one = ready_ident("host-c:3", ["robot1"], interfaces="x")
    sim = ready_ident("host-a:1", [], interfaces="x")
    assert doubled_robots([all3, sim]) == {}
    assert doubled_robots([all3], one) == {"robot1": ["host-b:2", "host-c:3"]}
    assert doubled_robots([all3, one, sim], sim) == {"robot1": ["host-b:2", "host-c:3"]}
    assert doubled_robots([one], one) == {}  # its own word, heard back, is one launcher
