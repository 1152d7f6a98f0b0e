"""Can a robot follow a reference? Its wheel speeds, computed as the controller computes them.

The controller turns a plan into reference poses with chord headings (and the plan's own headings
where it turns in place) and into the wheel speeds that move the robot model from one pose to the
next (:func:`mrnav_sim.model.kinematics.reference_wheel_speeds`). A reference that jumps in position
(a long step) or in heading (a new direction without its turn in place: a turn rate of the whole
angle in one sample) needs wheel speeds beyond the robot's limit there; it would throw the robot off
its path. Plain numpy, no ROS; times in seconds, lengths in metres.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds


def wheel_speed_problem(xy: np.ndarray, yaw: np.ndarray, t0: float, dt: float, robot: RobotParams) -> Optional[str]:
    """Why the reference ``xy`` (K, 2) [m] with headings ``yaw`` (K,) [rad], one sample every ``dt`` [s] from
    ``t0`` [s], cannot be followed (a wheel speed beyond ``robot.max_wheel_speed``), or None when it can.

    Sample 0 is where the robot is (its heading ``yaw[0]``); the controller's headings are the chords,
    except on the spot, where a change of ``yaw`` is a turn in place.
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2:
        return None
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    _, speeds = reference_wheel_speeds(xy, dt, robot, initial_yaw=float(yaw[0]), turn_yaw=yaw)
    peak = np.max(np.abs(speeds), axis=1)
    k = int(np.argmax(peak))
    if peak[k] <= robot.max_wheel_speed * (1.0 + 1e-6) + 1e-9:
        return None
    step = float(np.hypot(*(xy[k + 1] - xy[k])))
    what = "a jump in heading" if step <= robot.max_wheel_speed * dt else f"a step of {step:.3f} m"
    return (f"the reference would need {peak[k]:.3f} m/s at a wheel at {t0 + k * dt:.1f} s ({what} in one "
            f"{dt:g} s sample), beyond the {robot.max_wheel_speed:g} m/s wheel-speed limit")
