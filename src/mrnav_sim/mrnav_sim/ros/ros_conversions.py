"""Small conversions between numpy values and ROS messages, shared by every node (no policy, no rclpy)."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion


def time_msg(seconds: float) -> Time:
    """builtin_interfaces/Time for ``seconds`` >= 0 [s], rounded to the nanosecond."""
    total = int(round(seconds * 1e9))
    return Time(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def time_seconds(stamp: Time) -> float:
    """Seconds [s] of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def yaw_quaternion(yaw: float) -> Quaternion:
    """Quaternion of a rotation by ``yaw`` [rad] about +z (REP 103)."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def quaternion_yaw(q: Quaternion) -> float:
    """Yaw [rad] about +z of a quaternion (roll and pitch ignored), of any norm as tf2 reads it (``{z: 1, w: 1}``
    is pi/2: the rotation of the normalised quaternion)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)


def path_arrays(msg) -> tuple[str, np.ndarray, np.ndarray, np.ndarray]:
    """(frame_id, stamps (K,) [s], xy (K, 2) [m], yaw (K,) [rad]) of a nav_msgs/Path.

    The frame is the Path header's; a pose whose own frame differs (and is
    not empty) is reported as that frame so that validation rejects it.
    """
    frame = msg.header.frame_id
    for p in msg.poses:
        if p.header.frame_id and p.header.frame_id != frame:
            frame = p.header.frame_id
            break
    k = len(msg.poses)
    stamps = np.empty(k)
    xy = np.empty((k, 2))
    yaw = np.empty(k)
    for i, p in enumerate(msg.poses):
        stamps[i] = time_seconds(p.header.stamp)
        xy[i, 0] = p.pose.position.x
        xy[i, 1] = p.pose.position.y
        yaw[i] = quaternion_yaw(p.pose.orientation)
    return frame, stamps, xy, yaw


def final_turn_heading(msg) -> Optional[float]:
    """The last heading [rad] of a nav_msgs/Path that ends in a turn in place (its last two poses at one position,
    their headings apart: a plan's turn to its goal's yaw), else None (fewer than two poses, or a path that ends
    at its arrival heading: a goal without a yaw)."""
    if len(msg.poses) < 2:
        return None
    a, b = (p.pose for p in msg.poses[-2:])
    yaw_a, yaw_b = quaternion_yaw(a.orientation), quaternion_yaw(b.orientation)
    if (a.position.x, a.position.y) != (b.position.x, b.position.y) or yaw_a == yaw_b:
        return None
    return yaw_b


def odometry_values(msg) -> tuple[float, np.ndarray, np.ndarray]:
    """(t [s], pose (3,) [m, m, rad], body velocity (v [m/s], omega [rad/s])) of a nav_msgs/Odometry."""
    p = msg.pose.pose
    pose = np.array([p.position.x, p.position.y, quaternion_yaw(p.orientation)])
    tw = msg.twist.twist
    return time_seconds(msg.header.stamp), pose, np.array([tw.linear.x, tw.angular.z])
