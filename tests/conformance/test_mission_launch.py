"""launch_testing test of ``launch/mission.launch.py``: the graph from a launch description, its messages and exit codes.

A true ``launch_testing`` test: run it with ``launch_test tests/conformance/test_mission_launch.py``
or through pytest (launch_testing's pytest plugin collects it; ``make test`` does). It includes
the shipped launch file on a private ROS domain, waits for the planner's latched plans and for
every robot to report GOAL_REACHED with odometry flowing, for the start gate to finish, then
checks that every process of the launch ended with exit code 0 once launch stopped them.

Needs launch_testing (the ``../shared/ros2-tools`` wheelhouse, installed by ``make setup``).
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
import time
import unittest
from pathlib import Path

import pytest

launch_testing = pytest.importorskip(
    "launch_testing", reason="launch_testing is not installed: put the ros2-tools wheelhouse at ../shared/ros2-tools "
                             "(or name it with MRNAV_ROS2_TOOLS=DIR) and run make setup")

import launch  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.asserts  # noqa: E402
import launch_testing.markers  # noqa: E402
from launch.actions import IncludeLaunchDescription, SetEnvironmentVariable  # noqa: E402
from launch.launch_description_sources import PythonLaunchDescriptionSource  # noqa: E402

from mrnav_sim.ros.domain import pick_domain_id  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
LAUNCH_FILE = REPO / "launch" / "mission.launch.py"
ROBOTS = ("robot1", "robot2", "robot3")
HANG_GUARD = 240.0  # [s] only bounds a hang
DOMAIN = pick_domain_id()  # this module's own domain, held while the process lives


@pytest.mark.launch_test
@launch_testing.markers.keep_alive
def generate_test_description():
    out = tempfile.mkdtemp(prefix="mrnav-launch-test-")
    atexit.register(shutil.rmtree, out, ignore_errors=True)  # the launch's plan.json: nothing to keep after the test
    return launch.LaunchDescription([
        SetEnvironmentVariable("ROS_DOMAIN_ID", str(DOMAIN)),
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        SetEnvironmentVariable("PYTHONUNBUFFERED", "1"),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(str(LAUNCH_FILE)),
                                 launch_arguments={"out": out}.items()),
        launch_testing.actions.ReadyToTest(),
    ])


class TestMissionRuns(unittest.TestCase):
    """While the launch runs: plans, odometry and every robot at its goal, seen from a test node."""

    def test_plans_odometry_and_every_robot_at_its_goal(self, proc_info):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from mrnav_msgs.msg import ControllerStatus
        from mrnav_sim.ros import topics
        from nav_msgs.msg import Odometry, Path as PathMsg

        ctx = Context()
        rclpy.init(context=ctx, domain_id=DOMAIN)
        node = rclpy.create_node("launch_test_observer", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        plans, states, odom = {}, {}, []
        try:
            for r in ROBOTS:
                node.create_subscription(PathMsg, f"/{r}/plan", lambda m, r=r: plans.__setitem__(r, m), topics.LATCHED)
                node.create_subscription(ControllerStatus, f"/{r}/controller_status",
                                         lambda m, r=r: states.__setitem__(r, m.state), topics.LATCHED)
            node.create_subscription(Odometry, "/robot1/odom", odom.append, topics.STREAM)
            deadline = time.monotonic() + HANG_GUARD
            while not (len(plans) == 3 and all(states.get(r) == ControllerStatus.GOAL_REACHED for r in ROBOTS)
                       and len(odom) > 10):
                self.assertLess(time.monotonic(), deadline, f"hang: plans {sorted(plans)}, states {states}")
                ex.spin_once(timeout_sec=0.05)
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=ctx)
        for r in ROBOTS:
            self.assertEqual(plans[r].header.frame_id, "map")
            self.assertGreater(len(plans[r].poses), 10)
        self.assertEqual(odom[-1].header.frame_id, "map")
        self.assertEqual(odom[-1].child_frame_id, "robot1/base_link")
        # The gate ends by itself once every robot has arrived (it parks the graph in realtime).
        proc_info.assertWaitForShutdown(process="start_gate", timeout=60)


@launch_testing.post_shutdown_test()
class TestMissionExits(unittest.TestCase):
    """After launch stopped the graph: every process, the gate included, ended cleanly."""

    def test_every_process_exits_with_code_0(self, proc_info):
        names = sorted(p.process_details["name"] for p in proc_info.processes())
        self.assertEqual(len(names), 3 + len(ROBOTS), names)
        launch_testing.asserts.assertExitCodes(proc_info)
