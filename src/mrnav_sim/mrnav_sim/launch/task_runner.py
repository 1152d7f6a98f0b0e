"""The launcher's part of a task list: sends each due task as a ``/<robot>/navigate_to_pose`` goal.

Thin ROS adapter around :class:`mrnav_sim.launch.task_list.Schedule` (what is due, what ended).
"""
from __future__ import annotations

import math

from rclpy.action import ActionClient

from mrnav_msgs.action import NavigateToPose

from mrnav_sim.launch.task_list import Schedule, Task
from mrnav_sim.ros import topics

RESULT_NAMES = {NavigateToPose.Result.REACHED: "reached", NavigateToPose.Result.REJECTED: "rejected",
                NavigateToPose.Result.CANCELED: "canceled", NavigateToPose.Result.ABORTED: "aborted"}


class TaskRunner:
    """Action clients of the robots with tasks on ``node``; :meth:`poll` sends what is due."""

    def __init__(self, node, schedule: Schedule, say) -> None:
        self.node = node
        self.schedule = schedule
        self.say = say
        self.clients = {r: ActionClient(node, NavigateToPose, f"/{r}/{topics.NAVIGATE_ACTION}")
                        for r in {t.robot for t in schedule.tasks}}
        self.now = 0.0

    def poll(self, now: float) -> None:
        """Send every task due at simulated time ``now`` [s] whose robot's action server is up."""
        self.now = now
        for task in self.schedule.due(now):
            client = self.clients[task.robot]
            if not client.server_is_ready():
                continue
            goal = NavigateToPose.Goal()
            goal.pose.header.frame_id = topics.MAP_FRAME
            goal.pose.pose.position.x, goal.pose.pose.position.y = task.goal
            # an all-zero orientation says "no goal heading" (the default quaternion would mean yaw 0)
            goal.pose.pose.orientation.w = math.cos(0.5 * task.yaw) if task.yaw is not None else 0.0
            goal.pose.pose.orientation.z = math.sin(0.5 * task.yaw) if task.yaw is not None else 0.0
            self.schedule.start(task, now)
            yaw = "" if task.yaw is None else f", {task.yaw:.2f} rad"  # as the task table shows it
            self.say(f"mrnav: task {task.index}: {task.robot} to ({task.goal[0]:.2f}, {task.goal[1]:.2f}{yaw}) at "
                     f"t = {now:.1f} s")
            client.send_goal_async(goal).add_done_callback(lambda f, task=task: self._accepted(task, f))

    def _accepted(self, task: Task, future) -> None:
        handle = future.result()
        if not handle.accepted:
            self._ended(task, False, "rejected", "the action server did not accept the goal")
            return
        handle.get_result_async().add_done_callback(lambda f: self._result(task, f))

    def _result(self, task: Task, future) -> None:
        res = future.result().result
        name = RESULT_NAMES.get(int(res.code), f"code {res.code}")
        self._ended(task, res.code == NavigateToPose.Result.REACHED, name, res.reason)

    def _ended(self, task: Task, reached: bool, result: str, reason: str) -> None:
        self.schedule.end(task, reached, result, reason, self.now)
        self.say(f"mrnav: task {task.index}: {task.robot} {result}" + (f" ({reason})" if reason else ""))
