"""Oracle tracking under a disturbance profile: the errors the best-informed controller reaches on the same draws.

Pure numpy and scipy, no ROS. Used by ``bench/tracking.py`` to audit the "floors" of the realistic
profile (a figure is a floor only if no controller does better on that noise realisation).

The run
-------
The same protocol as :func:`mrnav_controller.evaluation.tracking.simulate`: reference poses with
chord headings, the robot at rest at reference pose 0, the commands through the simulator's own
:class:`mrnav_sim.sim.disturbances.Actuators` seeded by the profile (so the drops and the wheel noise
are the very draws every other controller of the benchmark meets). Errors against the true pose.

The oracles (short-horizon optimal control, solved with :func:`scipy.optimize.least_squares`)
---------------------------------------------------------------------------------------------
At every sample k the oracle plans the next ``horizon`` commands ``u(k) .. u(k + H - 1)`` within the
wheel limit (|u| <= ``max_wheel_speed``) that minimise, over the samples they move
(``k + L + 1 .. k + L + H``, L the latency), the sum of ``(position error / position_scale)^2 +
(heading error / yaw_scale)^2``; it sends ``u(k)`` and plans again at k + 1 (receding horizon,
warm-started). Its model of the robot is the simulator's exactly: Eqs. 1 to 3 driven by the wheel
speeds ``w (1 + bias)``, the wheels following the received commands with the first-order lag
``w <- w + g (u - w)`` (g = 1 - exp(-T / tau)) after ``L`` steps, the acceleration limit. It knows
the true pose, the true wheel speeds, the lag, the latency and the slip bias: everything a controller
could learn about its robot, more than ours sees (the MERNN is not told the bias, nor the true pose
under odometry noise). Two kinds:

- ``informed``: the future is unknown to it: it predicts with the noise at 0 and no drop, and it takes the
  commands in flight to be the ones it sent (a drop of the last ``L`` commands cannot be seen yet: the wheels
  have not had to follow them). It is a causal controller, so its errors are achieved figures: what
  perfect knowledge of the robot achieves against noise and drops nobody can foresee. They are not a
  lower bound (its cost is a sum of squares over a short horizon, not the largest error; a learned law
  may beat it at one instant).
- ``clairvoyant``: it also knows the future noise and drop draws of the run. Any causal controller's
  commands on this realisation are one command sequence, so the best sequence bounds every causal
  controller from below; the clairvoyant oracle finds a good sequence, so its errors bound that
  strict floor from above: a claimed floor above the clairvoyant's errors is not a floor.

A strict floor that holds for every controller: with latency ``L >= 1`` the robot at rest cannot
move during the first ``L`` steps (nothing was sent before sample 0), so the position error at
sample L is the reference's travel ``|xy(L) - xy(0)|`` whatever the commands
(:func:`start_floor`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from mrnav_sim.sim.disturbances import Actuators, Disturbances
from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds, step, wrap_angle

ORACLES = ("informed", "clairvoyant")


@dataclass(frozen=True)
class OracleConfig:
    """Weights and horizon of the oracle's optimal control.

    Attributes
    ----------
    horizon : planned commands per sample (receding horizon) [steps]
    position_scale : position error counted as 1 in the cost [m] (the goal's 2 cm)
    yaw_scale : heading error counted as 1 in the cost [rad] (the goal's 0.05 rad)
    """

    horizon: int = 5
    position_scale: float = 0.02
    yaw_scale: float = 0.05


def actuator_draws(profile: Disturbances, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The drop (K,) bool and wheel-noise (K, 2) N(0, 1) draws of one robot's :class:`Actuators` for ``steps`` steps.

    The same generator and order as :meth:`Actuators.apply` (per step: the drop draw, then the two
    wheels' noise), so step j of a simulated run met ``drops[j]`` and ``noise[j]``.
    """
    rng = np.random.default_rng([profile.seed, 1])
    drops = np.zeros(steps, dtype=bool)
    noise = np.zeros((steps, 2))
    for j in range(steps):
        drops[j] = rng.random(1)[0] < profile.command_drop_probability
        noise[j] = rng.standard_normal((1, 2))[0]
    return drops, noise


def start_floor(xy: np.ndarray, profile: Disturbances) -> float:
    """Position error [m] no controller can avoid: the reference's travel during the latency steps at the start."""
    pts = np.asarray(xy, dtype=float)
    lat = min(int(profile.command_latency_steps), pts.shape[0] - 1)
    return float(np.hypot(*(pts[lat] - pts[0])))


@dataclass
class OracleRun:
    """Arrays of one oracle run (K samples, K-1 steps): ``t`` (K,) [s], ``ref_poses``, ``poses`` (K, 3) [m, m, rad],
    ``commands`` (K-1, 2) [m/s]."""

    t: np.ndarray
    ref_poses: np.ndarray
    poses: np.ndarray
    commands: np.ndarray

    @property
    def errors(self) -> np.ndarray:
        """(K, 3) map-frame errors ``ref - robot`` against the true pose [m, m, rad] (yaw wrapped)."""
        e = self.ref_poses - self.poses
        e[:, 2] = wrap_angle(e[:, 2])
        return e


class _Model:
    """The oracle's copy of the robot: scalar Python for speed inside the optimiser (one robot)."""

    def __init__(self, profile: Disturbances, params: RobotParams, dt: float) -> None:
        tau = profile.actuator_time_constant_s
        self.g = -math.expm1(-dt / tau) if tau > 0 else 1.0
        self.max_change = profile.wheel_accel_limit_mps2 * dt if profile.wheel_accel_limit_mps2 > 0 else math.inf
        self.bias = (1.0 + profile.wheel_slip_bias[0], 1.0 + profile.wheel_slip_bias[1])
        self.sigma = profile.wheel_noise
        self.dt, self.base, self.vmax = dt, params.wheel_base, params.max_wheel_speed

    def rollout(self, pose, wheels, targets, noise, out) -> None:
        """Move ``pose`` (x, y, yaw) with ``wheels`` (wl, wr) through the wheel ``targets`` [(ul, ur), ...] of the
        steps, with the noise draws ``noise`` [(nl, nr), ...] (zeros: the expected motion); poses into ``out``."""
        x, y, th = pose
        wl, wr = wheels
        g, lim, dt = self.g, self.max_change, self.dt
        for j, (ul, ur) in enumerate(targets):
            dl, dr = g * (ul - wl), g * (ur - wr)
            wl += min(max(dl, -lim), lim)
            wr += min(max(dr, -lim), lim)
            gl = wl * (self.bias[0] + self.sigma * noise[j][0])
            gr = wr * (self.bias[1] + self.sigma * noise[j][1])
            peak = max(abs(gl), abs(gr))
            if peak > self.vmax:                      # kinematics.step saturates keeping the ratio
                gl, gr = gl * self.vmax / peak, gr * self.vmax / peak
            th += (gr - gl) / self.base * dt
            v = 0.5 * (gl + gr) * dt
            x += v * math.cos(th)
            y += v * math.sin(th)
            out[j] = (x, y, th)


def simulate_oracle(xy: np.ndarray, dt: float, params: RobotParams, profile: Disturbances, kind: str = "informed",
                    config: OracleConfig = OracleConfig()) -> OracleRun:
    """Run the ``kind`` oracle (one of :data:`ORACLES`) on the reference ``xy`` (K, 2) [m] under ``profile``."""
    if kind not in ORACLES:
        raise ValueError(f"unknown oracle {kind!r} (one of: {', '.join(ORACLES)})")
    ref_poses, ref_speeds = reference_wheel_speeds(np.asarray(xy, dtype=float), dt, params)
    k_samples = ref_poses.shape[0]
    steps = k_samples - 1
    lat, horizon = int(profile.command_latency_steps), int(config.horizon)
    drops, noise = actuator_draws(profile, steps + lat + horizon)
    if kind == "informed":
        future_noise = np.zeros_like(noise)
        future_drops = np.zeros_like(drops)
    else:
        future_noise, future_drops = noise, drops
    model = _Model(profile, params, dt)
    actuators = Actuators.from_config(profile, 1, dt)
    poses = np.empty((k_samples, 3))
    poses[0] = ref_poses[0]
    commands = np.zeros((steps, 2))
    vmax = params.max_wheel_speed
    plan = np.zeros((horizon, 2))
    ref_at = np.vstack([ref_poses, np.repeat(ref_poses[-1:], lat + horizon + 1, axis=0)])
    n_roll = lat + horizon
    out = np.zeros((n_roll, 3))
    pos_w, yaw_w = 1.0 / config.position_scale, 1.0 / config.yaw_scale
    for k in range(steps):
        # In flight: the commands for steps k .. k + L - 1, received at k - L .. k - 1 (history rows L-1 .. 0 before
        # this step's apply). The clairvoyant knows them; the informed oracle assumes what it sent arrived (a drop
        # shows only once the wheels have not followed, in the encoders L + 1 steps later).
        if kind == "clairvoyant":
            in_flight = [tuple(actuators.history[i, 0]) for i in range(lat - 1, -1, -1)]
        else:
            in_flight = [tuple(commands[j]) if j >= 0 else (0.0, 0.0) for j in range(k - lat, k)]
        last_received = tuple(actuators.received[0])
        wheels, pose = tuple(actuators.wheels[0]), tuple(poses[k])
        ref_window = ref_at[k + 1:k + 1 + n_roll]
        n_win = future_noise[k:k + n_roll]
        d_win = future_drops[k:k + horizon]

        def residuals(u: np.ndarray) -> np.ndarray:
            targets = list(in_flight)
            held = last_received
            for i in range(horizon):
                if not d_win[i]:
                    held = (u[2 * i], u[2 * i + 1])
                targets.append(held)
            model.rollout(pose, wheels, targets, n_win, out)
            seen = out[lat:]
            ref = ref_window[lat:]
            e = np.empty(3 * horizon)
            e[0::3] = (ref[:, 0] - seen[:, 0]) * pos_w
            e[1::3] = (ref[:, 1] - seen[:, 1]) * pos_w
            e[2::3] = wrap_angle(ref[:, 2] - seen[:, 2]) * yaw_w
            return e

        x0 = np.clip(np.vstack([plan[1:], plan[-1:]]).reshape(-1), -vmax, vmax)
        if k == 0:
            x0 = np.clip(np.tile(ref_speeds[0], horizon), -vmax, vmax)
        sol = least_squares(residuals, x0, bounds=(-vmax, vmax), method="trf", xtol=1e-10, ftol=1e-10)
        plan = sol.x.reshape(horizon, 2)
        commands[k] = plan[0]
        ground = actuators.apply(plan[0][None, :])
        poses[k + 1] = step(poses[k], ground[0], dt, params)
    return OracleRun(t=np.arange(k_samples) * dt, ref_poses=ref_poses, poses=poses, commands=commands)
