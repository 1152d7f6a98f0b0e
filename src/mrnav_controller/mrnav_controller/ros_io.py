"""Conversions between ROS messages and the plain values of :mod:`mrnav_controller.session` (thin, no logic)."""
from __future__ import annotations

import math

import numpy as np


def stamp_seconds(stamp) -> float:
    """Seconds [s] of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def quaternion_yaw(q) -> float:
    """Yaw [rad] about +z of a geometry_msgs/Quaternion (roll and pitch ignored)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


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
        stamps[i] = stamp_seconds(p.header.stamp)
        xy[i, 0] = p.pose.position.x
        xy[i, 1] = p.pose.position.y
        yaw[i] = quaternion_yaw(p.pose.orientation)
    return frame, stamps, xy, yaw


def odometry_values(msg) -> tuple[float, np.ndarray, np.ndarray]:
    """(t [s], pose (3,) [m, m, rad], body velocity (v [m/s], omega [rad/s])) of a nav_msgs/Odometry."""
    p = msg.pose.pose
    t = stamp_seconds(msg.header.stamp)
    pose = np.array([p.position.x, p.position.y, quaternion_yaw(p.orientation)])
    tw = msg.twist.twist
    return t, pose, np.array([tw.linear.x, tw.angular.z])
