"""planner_node: plans a scenario with QOPSO and publishes each robot's timed reference.

Parameters: :class:`mrnav_planner.config.PlannerNodeConfig` (``scenario`` file,
``seed``, ``report_file``, and every planner parameter).

Publishes (all latched: reliable + transient local, depth 1, so late joiners get them):

* ``/<robot>/plan`` nav_msgs/Path, frame ``map``; ``poses[k].header.stamp`` is
  the simulated time at which the robot should be there (``start_delay + k T``);
  orientation is the yaw quaternion about z; first pose = start, last = goal.
* ``/mrnav/obstacles`` visualization_msgs/MarkerArray, frame ``map``, for RViz.
* ``/mrnav/planner_progress`` std_msgs/String: one line about once a second while planning (also
  logged), so the launcher and a user see that long work goes on.

Planning runs in a one-shot timer, so the constructor never blocks. On an
invalid scenario (exit code 2) or a failed plan (exit code 3) the node logs the
reason, publishes nothing and exits; a failed plan's report (where and between whom,
:meth:`mrnav_planner.errors.PlanningError.report`) is written as ``plan_failure.json`` beside ``report_file``. After publishing it stays alive (latched
topics need a live publisher) until SIGINT/SIGTERM, then exits 0.

With ``serve_goals`` (default) it then serves goals at run time and re-plans around stopped robots:
:mod:`mrnav_planner.goal_server` (action ``/<robot>/navigate_to_pose``, topic ``/<robot>/goal_pose``).
Without goals and stopped robots it publishes nothing more: the mission is the scenario's, planned once.
"""
from __future__ import annotations

import json
import math
import pathlib
import sys
from types import SimpleNamespace
from typing import Optional

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.node import Node
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from mrnav_sim.launch.output_dir import FAILURE_FILE
from mrnav_sim.ros import topics
from mrnav_sim.model.geometry import Circle, Rectangle
from mrnav_sim.ros.node_main import spin_node
from mrnav_sim.ros.ros_params import declare_config
from mrnav_sim.model.scenario import Scenario, ScenarioError, load_scenario

from mrnav_planner.path.clearance import triangulate
from mrnav_planner.path.solo import shown_notes
from .config import PlannerNodeConfig
from .planner import Plan, PlanningError, Reference, plan
from .report import write_plan

EXIT_INVALID, EXIT_NO_PATH = 2, 3


def _stamp(t: float) -> Time:
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def path_message(robot_plan, frame: str = topics.MAP_FRAME, stamp: Optional[float] = None) -> Path:
    """nav_msgs/Path of one robot's timed reference (pose stamps = simulated times); the header is stamped ``stamp``
    [s] (when it was made; default: the first pose's time)."""
    msg = Path()
    msg.header.frame_id = frame
    ref = robot_plan.reference
    msg.header.stamp = _stamp(float(ref.t[0]) if stamp is None else float(stamp))
    for t, x, y, yaw in zip(ref.t, ref.x, ref.y, ref.yaw):
        ps = PoseStamped()
        ps.header.frame_id = frame
        ps.header.stamp = _stamp(float(t))
        ps.pose.position.x = float(x)
        ps.pose.position.y = float(y)
        ps.pose.orientation.z = math.sin(0.5 * float(yaw))
        ps.pose.orientation.w = math.cos(0.5 * float(yaw))
        msg.poses.append(ps)
    return msg


def track_message(track, params, dt: float, frame: str = topics.MAP_FRAME, stamp: Optional[float] = None) -> Path:
    """nav_msgs/Path of a re-planned :class:`mrnav_planner.live.fleet_table.Track` (its headings, else the chords'),
    its header stamped ``stamp`` [s] (the simulated time it is sent at)."""
    from mrnav_planner.live.fleet_table import chord_headings

    yaw = track.yaw if track.yaw is not None else chord_headings(track.xy)
    return path_message(SimpleNamespace(reference=Reference(t=track.t, x=track.xy[:, 0], y=track.xy[:, 1], yaw=yaw)),
                        frame, stamp)


def occupancy_grid(scenario: Scenario, frame: str = topics.MAP_FRAME) -> Optional[OccupancyGrid]:
    """The scenario map as ``nav_msgs/OccupancyGrid`` (0 free, 100 occupied, -1 unknown; rows from the origin up),
    as map_server publishes it on ``/map``; None without a map."""
    occ = scenario.occupancy
    if occ is None:
        return None
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    msg.info.resolution = float(occ.resolution)
    msg.info.height, msg.info.width = (int(v) for v in occ.values.shape)
    msg.info.origin.position.x, msg.info.origin.position.y = (float(v) for v in occ.origin)
    msg.info.origin.orientation.w = 1.0
    msg.data = occ.values.ravel().tolist()
    return msg


def obstacle_markers(scenario: Scenario, frame: str = topics.MAP_FRAME) -> MarkerArray:
    """One marker per obstacle (cylinder, cube or filled polygon), 0.3 m tall, grey."""
    out = MarkerArray()
    for i, ob in enumerate(scenario.obstacles):
        m = Marker()
        m.header.frame_id = frame
        m.ns = "obstacles"
        m.id = i
        m.action = Marker.ADD
        m.color.r = m.color.g = m.color.b = 0.45
        m.color.a = 1.0
        m.pose.orientation.w = 1.0
        if isinstance(ob, Circle):
            m.type = Marker.CYLINDER
            m.pose.position.x, m.pose.position.y, m.pose.position.z = float(ob.center[0]), float(ob.center[1]), 0.15
            m.scale.x = m.scale.y = 2.0 * ob.radius
            m.scale.z = 0.3
        elif isinstance(ob, Rectangle):
            (x0, y0), (x1, y1) = ob.lo, ob.hi
            m.type = Marker.CUBE
            m.pose.position.x, m.pose.position.y, m.pose.position.z = (x0 + x1) / 2, (y0 + y1) / 2, 0.15
            m.scale.x, m.scale.y, m.scale.z = x1 - x0, y1 - y0, 0.3
        else:
            m.type = Marker.TRIANGLE_LIST
            m.scale.x = m.scale.y = m.scale.z = 1.0
            for tri in triangulate(ob.array):
                for k in range(1, len(tri) - 1):  # fan of each convex piece
                    for v in (tri[0], tri[k], tri[k + 1]):
                        m.points.append(Point(x=float(v[0]), y=float(v[1]), z=0.0))
        out.markers.append(m)
    return out


class PlannerNode(Node):
    """Plans once (one-shot timer), publishes the latched plans and obstacles, then idles."""

    @property
    def stop_requested(self) -> bool:
        """True once the node failed: :func:`mrnav_sim.ros.node_main.spin_node` then ends with ``exit_code``."""
        return self.failure is not None

    @property
    def exit_code(self) -> int:
        return self.failure or 0

    def __init__(self, **kwargs) -> None:
        super().__init__("planner_node", **kwargs)
        self.failure: Optional[int] = None  # exit code once the node has failed (ends the spin loop)
        self.plan: Optional[Plan] = None
        self.goals = None  # GoalServer once the first plans are out (parameter serve_goals)
        self._latched: list = []
        try:
            self.config = declare_config(self, PlannerNodeConfig)
        except ValueError as exc:
            self.get_logger().error(f"invalid parameters: {exc}")
            self.failure = EXIT_INVALID
            return
        self._progress_pub = self.create_publisher(String, topics.PLANNER_PROGRESS, topics.LATCHED)
        self._timer = self.create_timer(0.0, self._plan_once)

    def _progress(self, text: str) -> None:
        """Log and publish one progress line of the planner."""
        self.get_logger().info(text)
        self._progress_pub.publish(String(data=text))

    def _plan_once(self) -> None:
        self._timer.cancel()
        cfg = self.config
        try:
            scenario = load_scenario(cfg.scenario)
        except ScenarioError as exc:
            self.get_logger().error(str(exc))
            self.failure = EXIT_INVALID
            return
        self._progress(f"planning {len(scenario.robots)} robot(s) of scenario {scenario.name!r}")
        try:
            result = plan(scenario, seed=cfg.seed, config=cfg.planner_config(), progress=self._progress)
        except PlanningError as exc:
            self.get_logger().error(exc.headline())
            self._progress_pub.publish(String(data=f"failed: {exc.headline()}"))
            if cfg.report_file:  # where and between whom, for bringup's figure of it
                failure_file = pathlib.Path(cfg.report_file).with_name(FAILURE_FILE)
                failure_file.write_text(json.dumps(exc.report()) + "\n")
            self.failure = EXIT_NO_PATH
            return
        self._progress_pub.publish(String(data=f"done: {len(result.robots)} plan(s)"))
        self.plan = result
        if cfg.report_file:
            write_plan(result, cfg.report_file)
        obstacles_pub = self.create_publisher(MarkerArray, topics.OBSTACLES, topics.LATCHED)
        obstacles_pub.publish(obstacle_markers(scenario))
        self._latched.append(obstacles_pub)
        grid = occupancy_grid(scenario)
        if grid is not None:  # the scenario's map, for RViz's Map display (as a map_server would)
            grid.header.stamp = grid.info.map_load_time = self.get_clock().now().to_msg()
            map_pub = self.create_publisher(OccupancyGrid, topics.MAP, topics.LATCHED)
            map_pub.publish(grid)
            self._latched.append(map_pub)
        if cfg.serve_goals:
            from .goal_server import GoalServer

            self.goals = GoalServer(self, scenario, result, cfg.planner_config(), cfg.seed, track_message)
        for r in result.robots:
            pub = self.create_publisher(Path, f"/{r.name}/{topics.PLAN}", topics.LATCHED)
            pub.publish(path_message(r))
            self._latched.append(pub)
            if cfg.serve_goals:
                self.goals.add_publisher(r.name, pub)
            self.get_logger().info(
                f"{r.name}: {r.length_m:.3f} m, {len(r.reference.t)} poses every {scenario.sample_time:g} s, "
                f"start delay {r.start_delay_s:.1f} s, {r.iterations} PSO iterations, "
                f"{1000 * r.planning_time_s:.0f} ms" + (f" ({'; '.join(shown_notes(r.notes))})" if shown_notes(r.notes) else ""))
        self.get_logger().info(f"published {len(result.robots)} plan(s) for scenario {scenario.name!r} "
                               f"(seed {cfg.seed})" + (f", report {cfg.report_file}" if cfg.report_file else ""))


def main(args: Optional[list] = None) -> None:
    """Console entry point: plan, publish, stay alive for late joiners until SIGINT/SIGTERM (exit 0);
    exit 2 for an invalid scenario and 3 when a robot has no path."""
    sys.exit(spin_node(PlannerNode, "planner_node", args, fatal=(ScenarioError, ValueError)))


if __name__ == "__main__":
    main()
