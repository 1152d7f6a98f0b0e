"""ORCA baseline for bench/fleet.py: optimal reciprocal collision avoidance driving differential-drive robots.

After J. van den Berg, S. J. Guy, M. Lin and D. Manocha, *Reciprocal n-Body Collision Avoidance*
(ISRR 2009 / Springer 2011), following the reference implementation RVO2 (``Agent::computeNewVelocity``,
``linearProgram1/2/3``) line by line for the agent-agent half-planes and the 2-D linear programs.

What is ours (said, not hidden):

* **Static obstacles** are not RVO2's obstacle polygons: each obstacle and wall within reach
  contributes a non-reciprocal ORCA half-plane against its closest point (a static disc of radius
  0, time horizon ``time_horizon_obst``), placed first so the linear program keeps them hard, as
  RVO2 does with its obstacle lines.
* **Preferred velocity** follows the robot's own QOPSO path (its solo waypoints) at the nominal
  speed, slowing down within 1 s of the goal; without it ORCA alone would not get around
  obstacles.
* **Differential drive:** the new holonomic velocity is turned into wheel speeds (drive along it
  at ``|u| cos(heading error)``, turn at ``k_turn`` x heading error, wheels saturated at the
  limit) and the robot moves by the same Eqs. 1-3 step as the simulator
  (:func:`mrnav_sim.model.kinematics.step`); as in RVO2, an agent's velocity for the next step is the
  velocity it chose. The preferred velocity is perturbed by up to ``perturb`` [m/s] in a random
  direction every step, as RVO2's examples do against symmetric deadlocks, with a larger amount
  than their 1e-4 because the differential-drive lag damps it (0.05 m/s measured to break the
  symmetric circle deadlock, 1e-4 and 0.01 do not). Each agent's
  radius is half the required centre distance plus ``buffer`` for the non-holonomic lag.

Pure numpy, one ``dt`` step at a time; no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time

import numpy as np
from scipy.spatial import cKDTree

from mrnav_sim.model.geometry import Circle
from mrnav_sim.model.kinematics import RobotParams, step, wrap_angle

EPS = 1e-5


def _det(a, b) -> float:
    return a[0] * b[1] - a[1] * b[0]


@dataclass
class Line:
    point: np.ndarray
    direction: np.ndarray


def _lp1(lines, no, radius, opt, direction_opt):
    line = lines[no]
    dot = float(line.point @ line.direction)
    disc = dot * dot + radius * radius - float(line.point @ line.point)
    if disc < 0.0:
        return None
    s = math.sqrt(disc)
    t_left, t_right = -dot - s, -dot + s
    for i in range(no):
        den = _det(line.direction, lines[i].direction)
        num = _det(lines[i].direction, line.point - lines[i].point)
        if abs(den) <= EPS:
            if num < 0.0:
                return None
            continue
        t = num / den
        if den >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return None
    if direction_opt:
        t = t_right if float(opt @ line.direction) > 0 else t_left
    else:
        t = float(line.direction @ (opt - line.point))
        t = min(max(t, t_left), t_right)
    return line.point + t * line.direction


def _lp2(lines, radius, opt, direction_opt):
    if direction_opt:
        result = opt * radius
    elif float(opt @ opt) > radius * radius:
        result = opt / np.linalg.norm(opt) * radius
    else:
        result = opt.copy()
    for i, line in enumerate(lines):
        if _det(line.direction, line.point - result) > 0.0:
            new = _lp1(lines, i, radius, opt, direction_opt)
            if new is None:
                return i, result
            result = new
    return len(lines), result


def _lp3(lines, n_static, begin, radius, result):
    distance = 0.0
    for i in range(begin, len(lines)):
        if _det(lines[i].direction, lines[i].point - result) > distance:
            proj = list(lines[:n_static])
            for j in range(n_static, i):
                d = _det(lines[i].direction, lines[j].direction)
                if abs(d) <= EPS:
                    if float(lines[i].direction @ lines[j].direction) > 0.0:
                        continue
                    point = 0.5 * (lines[i].point + lines[j].point)
                else:
                    point = lines[i].point + (_det(lines[j].direction, lines[i].point - lines[j].point) / d) * \
                        lines[i].direction
                direction = lines[j].direction - lines[i].direction
                direction = direction / np.linalg.norm(direction)
                proj.append(Line(point, direction))
            n, new = _lp2(proj, radius, np.array([-lines[i].direction[1], lines[i].direction[0]]), True)
            if n >= len(proj):
                result = new
            distance = _det(lines[i].direction, lines[i].point - result)
    return result


def orca_line(rel_pos, rel_vel, combined, horizon, dt, share):
    """RVO2's half-plane for one neighbour: ``share`` 0.5 (reciprocal) or 1 (static)."""
    dist_sq = float(rel_pos @ rel_pos)
    r_sq = combined * combined
    inv_h = 1.0 / horizon
    if dist_sq > r_sq:
        w = rel_vel - inv_h * rel_pos
        w_sq = float(w @ w)
        dot1 = float(w @ rel_pos)
        if dot1 < 0.0 and dot1 * dot1 > r_sq * w_sq:
            w_len = math.sqrt(w_sq)
            unit = w / w_len
            direction = np.array([unit[1], -unit[0]])
            u = (combined * inv_h - w_len) * unit
        else:
            leg = math.sqrt(dist_sq - r_sq)
            if _det(rel_pos, w) > 0.0:
                direction = np.array([rel_pos[0] * leg - rel_pos[1] * combined,
                                      rel_pos[0] * combined + rel_pos[1] * leg]) / dist_sq
            else:
                direction = -np.array([rel_pos[0] * leg + rel_pos[1] * combined,
                                       -rel_pos[0] * combined + rel_pos[1] * leg]) / dist_sq
            u = float(rel_vel @ direction) * direction - rel_vel
    else:
        w = rel_vel - rel_pos / dt
        w_len = float(np.linalg.norm(w))
        unit = w / w_len if w_len > 0 else np.array([1.0, 0.0])
        direction = np.array([unit[1], -unit[0]])
        u = (combined / dt - w_len) * unit
    return direction, u * share


def _closest_points(obstacles, bounds, p, reach):
    """Closest points [m] of the obstacles and walls within ``reach`` of ``p`` (2,)."""
    out = []
    for ob in obstacles:
        if isinstance(ob, Circle):
            c = np.asarray(ob.center, float)
            d = p - c
            n = float(np.linalg.norm(d))
            if n - ob.radius < reach and n > 0:
                out.append(c + d / n * ob.radius)
        else:
            v = ob.array
            a, b = v, np.roll(v, -1, axis=0)
            ab = b - a
            t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
            q = a + t[:, None] * ab
            k = int(np.argmin(np.hypot(*(q - p).T)))
            if np.hypot(*(q[k] - p)) < reach:
                out.append(q[k])
    xmin, ymin, xmax, ymax = bounds
    for q in ((xmin, p[1]), (xmax, p[1]), (p[0], ymin), (p[0], ymax)):
        if math.dist(q, p) < reach:
            out.append(np.array(q, float))
    return out


@dataclass
class OrcaResult:
    """Positions (K, N, 2) [m] every dt, arrival times [s] (None: not reached), compute time [s]."""

    xy: np.ndarray
    arrival: list
    seconds: float


def run_orca(scn, waypoints: list, time_limit: float, horizon: float = 3.0, horizon_obst: float = 1.0,
             neighbour_dist: float = 2.0, max_neighbours: int = 10, buffer: float = 0.01,
             k_turn: float = 3.0, goal_tol: float = 0.02, perturb: float = 0.05, seed: int = 0) -> OrcaResult:
    """Drive every robot of ``scn`` to its goal with ORCA along its ``waypoints`` ((M_i, 2) arrays)."""
    params: RobotParams = scn.robot
    dt, v_max = scn.sample_time, scn.nominal_speed
    n = len(scn.robots)
    need = 2 * params.radius + scn.clearance
    r_agent = 0.5 * need + buffer
    r_static = scn.safety_radius + buffer
    goals = np.array([t.goal for t in scn.robots], float)
    state = np.zeros((n, 3))
    for i, t in enumerate(scn.robots):
        w = waypoints[i]
        d = w[1] - w[0] if len(w) > 1 else np.array([1.0, 0.0])
        state[i] = [t.start[0], t.start[1], math.atan2(d[1], d[0]) if t.start_yaw is None else t.start_yaw]
    vel = np.zeros((n, 2))
    target = np.ones(n, dtype=int)
    arrival: list = [None] * n
    frames = [state[:, :2].copy()]
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    steps = int(time_limit / dt)
    for k in range(steps):
        pos = state[:, :2]
        tree = cKDTree(pos)
        new_vel = np.zeros((n, 2))
        for i in range(n):
            w = waypoints[i]
            while target[i] < len(w) - 1 and math.dist(pos[i], w[target[i]]) < 0.25:
                target[i] += 1
            to = w[min(target[i], len(w) - 1)] - pos[i]
            dist_goal = float(np.linalg.norm(goals[i] - pos[i]))
            speed = min(v_max, dist_goal / 1.0)
            norm = float(np.linalg.norm(to))
            pref = to / norm * speed if norm > 1e-9 else np.zeros(2)
            # as RVO2's examples do: "perturb a little to avoid deadlocks due to perfect symmetry"
            a = rng.uniform(0, 2 * math.pi)
            pref = pref + rng.uniform(0, perturb) * np.array([math.cos(a), math.sin(a)])
            lines = []
            for q in _closest_points(scn.obstacles, scn.workspace.bounds, pos[i], r_static + v_max * horizon_obst):
                direction, u = orca_line(q - pos[i], vel[i], r_static, horizon_obst, dt, 1.0)
                lines.append(Line(vel[i] + u, direction))
            n_static = len(lines)
            idx = tree.query_ball_point(pos[i], neighbour_dist)
            idx = sorted((j for j in idx if j != i), key=lambda j: float(np.sum((pos[j] - pos[i]) ** 2)))
            for j in idx[:max_neighbours]:
                direction, u = orca_line(pos[j] - pos[i], vel[i] - vel[j], 2 * r_agent, horizon, dt, 0.5)
                lines.append(Line(vel[i] + u, direction))
            fail, result = _lp2(lines, v_max, pref, False)
            if fail < len(lines):
                result = _lp3(lines, n_static, fail, v_max, result)
            new_vel[i] = result
        # differential drive: follow the holonomic velocity
        heading = np.arctan2(new_vel[:, 1], new_vel[:, 0])
        err = wrap_angle(heading - state[:, 2])
        speed = np.linalg.norm(new_vel, axis=1)
        v = speed * np.maximum(np.cos(err), 0.0)
        omega = np.where(speed > 1e-6, k_turn * err, 0.0)
        half = 0.5 * params.wheel_base
        wheels = np.column_stack([v - omega * half, v + omega * half])
        peak = np.max(np.abs(wheels), axis=1, keepdims=True)
        wheels = np.where(peak > params.max_wheel_speed, wheels * params.max_wheel_speed / np.maximum(peak, 1e-12),
                          wheels)
        state = step(state, wheels, dt, params)
        vel = new_vel  # as RVO2: an agent's velocity is the one it chose (the robot tracks it)
        frames.append(state[:, :2].copy())
        d_goal = np.hypot(*(state[:, :2] - goals).T)
        for i in range(n):
            if d_goal[i] <= goal_tol:
                if arrival[i] is None:
                    arrival[i] = (k + 1) * dt
            else:
                arrival[i] = None
        if all(a is not None for a in arrival):
            break
    return OrcaResult(xy=np.array(frames), arrival=arrival, seconds=time.perf_counter() - t0)
