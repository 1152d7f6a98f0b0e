"""Per-robot step messages packed into one batch message and back, field for field (ROS adapter).

Used by the step bridge (:mod:`mrnav_sim.ros.step_bridge`) of a split graph: the odometry of every remote
robot goes out as one ``mrnav_msgs/OdometryBatch`` per step, their wheel commands come back as one
``mrnav_msgs/WheelVelocitiesBatch``. Each codec has

- ``Rows``: the rows of a batch being collected (``add(robot, msg)`` copies the values at once, so the
  publisher may refill its message object afterwards; ``message()`` builds the batch; ``clear()``);
- ``new_message(robot)``: the per-robot message object a receiver refills for each row;
- ``fill(msg, batch, j)``: writes row ``j`` of ``batch`` into ``msg`` and returns it. The stamp is always a
  new ``builtin_interfaces/Time`` (a controller keeps the odometry's stamp object in its command);
- ``row_strings(robot)``: the values of the batch's string columns (besides the robot name) that the mrnav nodes
  send for ``robot`` (a bag recorder prepares its rows' templates with them).

What a batch carries is what the mrnav nodes fill: the simulator's odometry sets the stamp, the position's x
and y, the orientation's z and w and the twist's linear x and angular z (frames ``map`` and
``<robot>/base_link``); everything else is 0 in both. A controller's command sets stamp, frame and the two
wheel speeds. The round trip is exact (``tests/test_step_bridge.py``). ``TrackingErrorCodec`` carries a
controller's ``/<robot>/tracking_error`` (stamp and the nine errors; frame ``map``) to bag recorders only.
"""
from __future__ import annotations

import array
import operator

from builtin_interfaces.msg import Time
from mrnav_msgs.msg import OdometryBatch, TrackingError, TrackingErrorBatch, WheelVelocities, WheelVelocitiesBatch
from nav_msgs.msg import Odometry

from mrnav_sim.ros import topics


class OdometryCodec:
    """nav_msgs/Odometry of several robots <-> mrnav_msgs/OdometryBatch."""

    msg_type = Odometry
    batch_type = OdometryBatch

    class Rows:
        __slots__ = ("robots", "sec", "nanosec", "x", "y", "qz", "qw", "v", "omega", "var_x", "var_y", "var_yaw", "var_v",
                     "var_omega")

        def __init__(self) -> None:
            self.clear()

        def clear(self) -> None:
            self.robots, self.sec, self.nanosec = [], [], []
            self.x, self.y, self.qz, self.qw, self.v, self.omega = [], [], [], [], [], []
            self.var_x, self.var_y, self.var_yaw = [], [], []
            self.var_v, self.var_omega = [], []

        def __len__(self) -> int:
            return len(self.robots)

        def add(self, robot: str, msg: Odometry) -> None:
            stamp, pose, twist = msg.header.stamp, msg.pose.pose, msg.twist.twist
            self.robots.append(robot)
            self.sec.append(stamp.sec)
            self.nanosec.append(stamp.nanosec)
            self.x.append(pose.position.x)
            self.y.append(pose.position.y)
            self.qz.append(pose.orientation.z)
            self.qw.append(pose.orientation.w)
            self.v.append(twist.linear.x)
            self.omega.append(twist.angular.z)
            cov = msg.pose.covariance
            self.var_x.append(float(cov[0]))
            self.var_y.append(float(cov[7]))
            self.var_yaw.append(float(cov[35]))
            cov = msg.twist.covariance
            self.var_v.append(float(cov[0]))
            self.var_omega.append(float(cov[35]))

        def message(self) -> OdometryBatch:
            batch = OdometryBatch()
            batch.header.frame_id = topics.MAP_FRAME
            sec, nanosec = max(zip(self.sec, self.nanosec))  # the latest stamp
            batch.header.stamp = Time(sec=sec, nanosec=nanosec)
            batch.robot_names = self.robots
            batch.stamp_sec, batch.stamp_nanosec = self.sec, self.nanosec
            batch.x, batch.y, batch.qz, batch.qw, batch.v, batch.omega = (self.x, self.y, self.qz, self.qw,
                                                                            self.v, self.omega)
            # exact odometry (no disturbance, the default) has all-zero covariances: sent as empty arrays
            if any(self.var_x) or any(self.var_y) or any(self.var_yaw):
                batch.var_x, batch.var_y, batch.var_yaw = self.var_x, self.var_y, self.var_yaw
            if any(self.var_v) or any(self.var_omega):
                batch.var_v, batch.var_omega = self.var_v, self.var_omega
            return batch

    @staticmethod
    def row_strings(robot: str) -> tuple:
        return ()

    @staticmethod
    def new_message(robot: str) -> Odometry:
        msg = Odometry()
        msg.header.frame_id = topics.MAP_FRAME
        msg.child_frame_id = topics.base_frame(robot)
        return msg

    @staticmethod
    def fill(msg: Odometry, batch: OdometryBatch, j: int) -> Odometry:
        msg.header.stamp = Time(sec=batch.stamp_sec[j], nanosec=batch.stamp_nanosec[j])
        pose = msg.pose.pose
        pose.position.x = batch.x[j]
        pose.position.y = batch.y[j]
        pose.orientation.z = batch.qz[j]
        pose.orientation.w = batch.qw[j]
        msg.twist.twist.linear.x = batch.v[j]
        msg.twist.twist.angular.z = batch.omega[j]
        cov = msg.pose.covariance
        cov[0], cov[7], cov[35] = (batch.var_x[j], batch.var_y[j], batch.var_yaw[j]) if len(batch.var_x) else (0.0,) * 3
        cov = msg.twist.covariance
        cov[0], cov[35] = (batch.var_v[j], batch.var_omega[j]) if len(batch.var_v) else (0.0, 0.0)
        return msg


class WheelVelocitiesCodec:
    """mrnav_msgs/WheelVelocities of several robots <-> mrnav_msgs/WheelVelocitiesBatch."""

    msg_type = WheelVelocities
    batch_type = WheelVelocitiesBatch

    class Rows:
        __slots__ = ("robots", "sec", "nanosec", "frames", "left", "right")

        def __init__(self) -> None:
            self.clear()

        def clear(self) -> None:
            self.robots, self.sec, self.nanosec, self.frames, self.left, self.right = [], [], [], [], [], []

        def __len__(self) -> int:
            return len(self.robots)

        def add(self, robot: str, msg: WheelVelocities) -> None:
            self.robots.append(robot)
            self.sec.append(msg.header.stamp.sec)
            self.nanosec.append(msg.header.stamp.nanosec)
            self.frames.append(msg.header.frame_id)
            self.left.append(msg.left)
            self.right.append(msg.right)

        def message(self) -> WheelVelocitiesBatch:
            batch = WheelVelocitiesBatch()
            sec, nanosec = max(zip(self.sec, self.nanosec))  # the latest stamp
            batch.header.stamp = Time(sec=sec, nanosec=nanosec)
            batch.robot_names = self.robots
            batch.stamp_sec, batch.stamp_nanosec, batch.frame_ids = self.sec, self.nanosec, self.frames
            batch.left, batch.right = self.left, self.right
            return batch

    @staticmethod
    def row_strings(robot: str) -> tuple:
        """A controller's command is stamped in its robot's base frame."""
        return (topics.base_frame(robot),)

    @staticmethod
    def new_message(robot: str) -> WheelVelocities:
        return WheelVelocities()

    @staticmethod
    def fill(msg: WheelVelocities, batch: WheelVelocitiesBatch, j: int) -> WheelVelocities:
        msg.header.stamp = Time(sec=batch.stamp_sec[j], nanosec=batch.stamp_nanosec[j])
        msg.header.frame_id = batch.frame_ids[j]
        msg.left = batch.left[j]
        msg.right = batch.right[j]
        return msg


ERROR_VALUES = ("ex", "ey", "eyaw", "ex_map", "ey_map", "eyaw_map", "x_ref", "y_ref", "yaw_ref")
"""The float64 fields of a TrackingError, named alike in the message and (as arrays) in the batch."""
_ERROR_VALUES = operator.attrgetter(*ERROR_VALUES)  # those of one message as a tuple, in one C call


class TrackingErrorCodec:
    """mrnav_msgs/TrackingError of several robots <-> mrnav_msgs/TrackingErrorBatch (for bag recorders)."""

    msg_type = TrackingError
    batch_type = TrackingErrorBatch
    VALUES = ERROR_VALUES

    class Rows:
        __slots__ = ("robots", "sec", "nanosec", "rows")

        def __init__(self) -> None:
            self.clear()

        def clear(self) -> None:
            self.robots, self.sec, self.nanosec, self.rows = [], [], [], []

        def __len__(self) -> int:
            return len(self.robots)

        def add(self, robot: str, msg: TrackingError) -> None:
            stamp = msg.header.stamp
            self.robots.append(robot)
            self.sec.append(stamp.sec)
            self.nanosec.append(stamp.nanosec)
            self.rows.append(_ERROR_VALUES(msg))  # one C call for the nine values; columns made by message()

        def add_values(self, robot: str, sec: int, nanosec: int, values: tuple) -> None:
            """A row without a message: the stamp and the nine floats in ``ERROR_VALUES`` order (see
            :data:`mrnav_sim.ros.step_bridge.ROW_HOOK`)."""
            self.robots.append(robot)
            self.sec.append(sec)
            self.nanosec.append(nanosec)
            self.rows.append(values)

        def message(self) -> TrackingErrorBatch:
            batch = TrackingErrorBatch()
            batch.header.frame_id = topics.MAP_FRAME
            sec, nanosec = max(zip(self.sec, self.nanosec))  # the latest stamp
            batch.header.stamp = Time(sec=sec, nanosec=nanosec)
            batch.robot_names = self.robots
            batch.stamp_sec, batch.stamp_nanosec = self.sec, self.nanosec
            for column, name in zip(zip(*self.rows), TrackingErrorCodec.VALUES):
                setattr(batch, name, array.array("d", column))
            return batch

    @staticmethod
    def row_strings(robot: str) -> tuple:
        return ()

    @staticmethod
    def new_message(robot: str) -> TrackingError:
        msg = TrackingError()
        msg.header.frame_id = topics.MAP_FRAME
        return msg

    @staticmethod
    def fill(msg: TrackingError, batch: TrackingErrorBatch, j: int) -> TrackingError:
        msg.header.stamp = Time(sec=batch.stamp_sec[j], nanosec=batch.stamp_nanosec[j])
        for name in TrackingErrorCodec.VALUES:
            setattr(msg, name, getattr(batch, name)[j])
        return msg
