"""Training data: random smooth reference paths and closed-loop rollouts labelled by the teacher law.

Pure numpy + scipy, no ROS. Never uses the paper's Eqs. 14 to 18 or any
benchmark reference: every path is drawn from a seeded random generator.

References
----------
Two families, both sampled every ``T``:

- *curvature paths*: speed and curvature are cubic splines through random
  knots (speed in ``[speed_min, speed_max]``, curvature up to a per-path
  bound drawn log-uniformly in ``[curvature_min, curvature_max]``), some
  starting from rest; the speed is lowered wherever a wheel would exceed
  ``wheel_speed_margin * max_wheel_speed``; integrated with 10 sub-steps per
  sample.
- *graph paths* ``y = f(x)``: a random smooth function (a few sines) sampled at
  uniform x steps (the speed then varies with the slope, as for a path
  given as a polynomial), randomly rotated.
- *stop-and-go* (a share ``stop_and_go_fraction`` of the above): the path is
  re-timed so that the reference waits (repeated samples, ``stop_wait_s``)
  and changes speed abruptly (``stop_speed_factor`` of the original pace),
  as the fleet coordination makes robots stop and start mid-path.
- *QOPSO references* (``planner_maps`` > 0): the timed references that
  :func:`mrnav_planner.planner.plan` makes on random maps
  (:func:`mrnav_planner.randmaps.random_scenario`, seeds from
  ``planner_seed_base``), cut into windows of ``steps`` steps (they start and
  stop at rest, as the plans the node receives). Used only if the planner
  package is importable; :func:`planner_references` says what happened.

Rollouts
--------
Each path is driven closed loop through the kinematic model (Eqs. 1 to 3)
from a perturbed start (none, small or large offsets), with multiplicative
wheel-speed noise, either by the teacher itself or (for data aggregation,
"DAgger") by a network being trained. With domain randomisation
(:mod:`mrnav_controller.training.randomisation`) a share of the paths drives through
the simulator's disturbance core instead (lag, latency, drops, slip, noise,
noisy odometry), each path with its own parameters; features and labels
then use the pose the controller sees (the odometry estimate) and the wheel
speeds the encoders measure; with the randomisation's ``predictor`` the
features are those the actuator predictor makes (the pose, wheel speeds and
reference ``L`` steps ahead, :mod:`mrnav_controller.control.predictor`) and
the command goes through its lag inversion. Every sample records the full feature
vector (:data:`mrnav_controller.network.features.FEATURES`) and the *teacher's*
wheel speeds for that state, so the data holds errors and the corrections
that remove them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.interpolate import CubicSpline

from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds, saturate, step

from mrnav_controller.control.predictor import ActuatorPredictor
from mrnav_controller.network.features import robot_frame_errors_batch
from mrnav_controller.network.mernn import MernnWeights, forward_step, MernnState
from mrnav_controller.training.randomisation import RandomisationConfig, sample_robots
from mrnav_controller.training.teacher import teacher_wheel_speeds


@dataclass(frozen=True)
class DatasetConfig:
    """Parameters of the generated data (see the module docstring). Lengths [m], speeds [m/s], times [s]."""

    n_paths: int = 400
    steps: int = 150
    speed_min: float = 0.03
    speed_max: float = 0.7
    curvature_min: float = 0.05
    curvature_max: float = 3.0
    knot_spacing: float = 3.0
    wheel_speed_margin: float = 0.9
    from_rest_fraction: float = 0.3
    graph_fraction: float = 0.3
    offset_small_xy: float = 0.01
    offset_small_yaw: float = 0.02
    offset_large_xy: float = 0.15
    offset_large_yaw: float = 0.35
    offset_fractions: tuple[float, float, float] = (0.2, 0.4, 0.4)
    wheel_noise_max: float = 0.07
    planner_maps: int = 0
    planner_seed_base: int = 500_000
    stop_and_go_fraction: float = 0.0
    stop_wait_s: tuple[float, float] = (0.5, 3.0)
    stop_speed_factor: tuple[float, float] = (0.3, 1.0)


@dataclass
class Dataset:
    """Rollout data of N paths of L steps.

    Attributes
    ----------
    features : (N, L, 7) raw features (``FEATURES`` order)
    targets : (N, L, 2) teacher wheel speeds [m/s]
    ref_xy : (N, L + 1, 2) reference positions [m]
    """

    features: np.ndarray
    targets: np.ndarray
    ref_xy: np.ndarray

    def subset(self, index: np.ndarray) -> "Dataset":
        return Dataset(self.features[index], self.targets[index], self.ref_xy[index])

    @staticmethod
    def concat(parts: list["Dataset"]) -> "Dataset":
        return Dataset(np.concatenate([p.features for p in parts]), np.concatenate([p.targets for p in parts]),
                       np.concatenate([p.ref_xy for p in parts]))


def _curvature_path(rng: np.random.Generator, cfg: DatasetConfig, params: RobotParams, dt: float) -> np.ndarray:
    n = cfg.steps + 1
    duration = cfg.steps * dt
    n_knots = max(2, int(np.ceil(duration / cfg.knot_spacing)) + 1)
    tk = np.linspace(0.0, duration, n_knots)
    kmax = float(np.exp(rng.uniform(np.log(cfg.curvature_min), np.log(cfg.curvature_max))))
    kappa_knots = rng.uniform(-kmax, kmax, n_knots)
    if rng.random() < 0.15:
        kappa_knots[:] = rng.uniform(-kmax, kmax)  # constant arc
    v_lo = rng.uniform(cfg.speed_min, cfg.speed_max)
    v_hi = rng.uniform(cfg.speed_min, cfg.speed_max)
    speed_knots = rng.uniform(min(v_lo, v_hi), max(v_lo, v_hi), n_knots)
    sub = 10
    ts = np.linspace(0.0, duration, (n - 1) * sub + 1)
    kappa = np.clip(CubicSpline(tk, kappa_knots)(ts), -kmax, kmax)
    speed = np.clip(CubicSpline(tk, speed_knots)(ts), cfg.speed_min, cfg.speed_max)
    if rng.random() < cfg.from_rest_fraction:
        ramp = rng.uniform(0.5, 3.0)
        speed = speed * np.clip(ts / ramp, 0.0, 1.0)
    limit = cfg.wheel_speed_margin * params.max_wheel_speed
    speed = np.minimum(speed, limit / (1.0 + np.abs(kappa) * 0.5 * params.wheel_base))
    h = dt / sub
    yaw = rng.uniform(-np.pi, np.pi) + np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] * kappa[1:] +
                                                                              speed[:-1] * kappa[:-1]) * h)])
    vmid = 0.5 * (speed[1:] + speed[:-1])
    ymid = 0.5 * (yaw[1:] + yaw[:-1])
    x = np.concatenate([[0.0], np.cumsum(vmid * np.cos(ymid) * h)])
    y = np.concatenate([[0.0], np.cumsum(vmid * np.sin(ymid) * h)])
    return np.column_stack([x, y])[::sub]


def _graph_path(rng: np.random.Generator, cfg: DatasetConfig, params: RobotParams, dt: float) -> np.ndarray:
    n = cfg.steps + 1
    dx = rng.uniform(cfg.speed_min, 0.6 * cfg.speed_max) * dt
    x = np.arange(n) * dx
    length = x[-1]
    y = np.zeros(n)
    for _ in range(3):
        wavelength = rng.uniform(0.5, 4.0) * max(length, 0.5)
        amp = rng.uniform(0.0, 0.25) * wavelength / (2 * np.pi)  # slope up to ~0.25 per term
        y += amp * np.sin(2 * np.pi * x / wavelength + rng.uniform(0, 2 * np.pi))
    y += rng.uniform(-1.5, 1.5) * x  # a mean slope
    ang = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(ang), np.sin(ang)
    xy = np.column_stack([c * x - s * y, s * x + c * y])
    _, w = reference_wheel_speeds(xy, dt, params)
    peak = np.max(np.abs(w))
    limit = cfg.wheel_speed_margin * params.max_wheel_speed
    if peak > limit:
        xy = xy * (limit / peak)  # slower and tighter: scaling space scales speed, keeps headings
    return xy


def stop_and_go(xy: np.ndarray, rng: np.random.Generator, cfg: DatasetConfig, dt: float) -> np.ndarray:
    """Re-time a reference (K, 2) [m] with waits and abrupt speed changes; same K samples, same start.

    Progress along the original samples is piecewise constant per step: waits
    of ``stop_wait_s`` seconds (the sample repeated) and stretches of 1 to 4 s
    at ``stop_speed_factor`` times the original pace (never faster, so the
    wheel limits of the original still hold).
    """
    n = xy.shape[0]
    index = np.empty(n)
    progress, k = 0.0, 0
    while k < n:
        if rng.random() < 0.35:
            rate, length = 0.0, int(round(rng.uniform(*cfg.stop_wait_s) / dt))
        else:
            rate, length = rng.uniform(*cfg.stop_speed_factor), int(round(rng.uniform(1.0, 4.0) / dt))
        for _ in range(max(length, 1)):
            if k >= n:
                break
            index[k] = progress
            progress = min(progress + rate, n - 1.0)
            k += 1
    lo = np.floor(index).astype(int)
    hi = np.minimum(lo + 1, n - 1)
    frac = (index - lo)[:, None]
    return xy[lo] * (1.0 - frac) + xy[hi] * frac


def random_references(rng: np.random.Generator, cfg: DatasetConfig, params: RobotParams, dt: float,
                      n_paths: Optional[int] = None) -> np.ndarray:
    """(N, steps + 1, 2) random smooth reference positions [m], each starting at the origin."""
    n_paths = cfg.n_paths if n_paths is None else n_paths
    out = np.empty((n_paths, cfg.steps + 1, 2))
    for i in range(n_paths):
        if rng.random() < cfg.graph_fraction:
            out[i] = _graph_path(rng, cfg, params, dt)
        else:
            out[i] = _curvature_path(rng, cfg, params, dt)
        if cfg.stop_and_go_fraction > 0 and rng.random() < cfg.stop_and_go_fraction:
            out[i] = stop_and_go(out[i], rng, cfg, dt)
    return out


def _start_offsets(rng: np.random.Generator, cfg: DatasetConfig, n: int) -> np.ndarray:
    kind = rng.choice(3, size=n, p=np.asarray(cfg.offset_fractions) / np.sum(cfg.offset_fractions))
    off = np.zeros((n, 3))
    small = kind == 1
    large = kind == 2
    off[small, :2] = rng.normal(0.0, cfg.offset_small_xy, (np.count_nonzero(small), 2))
    off[small, 2] = rng.normal(0.0, cfg.offset_small_yaw, np.count_nonzero(small))
    off[large, :2] = rng.uniform(-cfg.offset_large_xy, cfg.offset_large_xy, (np.count_nonzero(large), 2))
    off[large, 2] = rng.uniform(-cfg.offset_large_yaw, cfg.offset_large_yaw, np.count_nonzero(large))
    return off


def rollout(ref_xy: np.ndarray, rng: np.random.Generator, cfg: DatasetConfig, params: RobotParams, dt: float,
            gain: float, lookahead: float, driver: Optional[tuple[MernnWeights, np.ndarray, np.ndarray, float]] = None,
            randomisation: Optional[RandomisationConfig] = None, rng_dr: Optional[np.random.Generator] = None
            ) -> Dataset:
    """Closed-loop rollouts of all paths at once, labelled by the teacher.

    Parameters
    ----------
    ref_xy : (N, L + 1, 2) references [m]
    rng : seeded generator (offsets and noise)
    cfg : DatasetConfig
    params : RobotParams
    dt : sample time [s]
    gain, lookahead : teacher gains (see :mod:`mrnav_controller.training.teacher`)
    driver : optional ``(weights, columns, input_scale, input_clip)``
        Drive the robots with this network instead of the teacher (labels
        stay the teacher's).
    randomisation, rng_dr : optional domain randomisation and its own seeded
        generator (so the other random streams stay what they were).
    """
    n, k1, _ = ref_xy.shape
    steps = k1 - 1
    ref_poses = np.empty((n, k1, 3))
    ref_speeds = np.empty((n, steps, 2))
    for i in range(n):
        ref_poses[i], ref_speeds[i] = reference_wheel_speeds(ref_xy[i], dt, params)
    pose = ref_poses[:, 0] + _start_offsets(rng, cfg, n)
    noise = rng.uniform(0.0, cfg.wheel_noise_max, n)
    measured = np.zeros((n, 2))
    feats = np.empty((n, steps, 7))
    targets = np.empty((n, steps, 2))
    state = MernnState.zeros(driver[0].n_hidden) if driver is not None else None
    dr = randomisation is not None and randomisation.enabled
    if dr:
        actuators, odometry, _ = sample_robots(randomisation, rng_dr, n, dt, noise)
    predictor = ActuatorPredictor.matching(actuators, params) if dr and randomisation.predictor else None
    seen = pose
    for k in range(steps):
        if predictor is not None:
            ahead, wheels, ref_ahead = predictor.predict(seen, measured, ref_poses[:, k], ref_speeds[:, k])
        else:
            ahead, wheels, ref_ahead = seen, measured, ref_poses[:, k]
        err = robot_frame_errors_batch(ahead, ref_ahead)
        feats[:, k, 0:2] = wheels
        feats[:, k, 2:5] = err
        feats[:, k, 5:7] = ref_speeds[:, k]
        teach = teacher_wheel_speeds(err, ref_speeds[:, k], params, gain, lookahead)
        targets[:, k] = teach
        if driver is None:
            cmd = teach
        else:
            weights, columns, scale, clip = driver
            d = np.clip(feats[:, k, columns] / scale, -clip, clip)
            y, state = forward_step(weights, d, state)
            cmd, _ = saturate(y * params.max_wheel_speed, params.max_wheel_speed)
        if predictor is not None:
            cmd, _ = predictor.invert(cmd, wheels)
            predictor.sent_command(cmd)
        if dr:
            pose = step(pose, actuators.apply(cmd), dt, params)
            seen = odometry.observe(pose)
            measured = actuators.wheels
            continue
        actual, _ = saturate(cmd * (1.0 + noise[:, None] * rng.standard_normal((n, 2))), params.max_wheel_speed)
        pose = step(pose, actual, dt, params)
        seen = pose
        measured = actual
    return Dataset(features=feats, targets=targets, ref_xy=ref_xy)


def planner_references(cfg: DatasetConfig, params: RobotParams, dt: float, seed: int) -> tuple[np.ndarray, str]:
    """QOPSO references on ``cfg.planner_maps`` random maps, as (M, steps + 1, 2) windows [m], and a note.

    A missing planner package is reported in the note. A map the planner finds no path on
    (:class:`mrnav_planner.planner.PlanningError`) is skipped, counted and named in the note with
    its reason; any other exception is a bug and propagates (it is never turned silently into
    fewer references).
    """
    n = cfg.steps + 1
    if cfg.planner_maps <= 0:
        return np.zeros((0, n, 2)), "planner references disabled"
    try:
        from mrnav_planner.planner import PlanningError, plan
        from mrnav_planner.randmaps import random_scenario
    except ImportError as exc:  # the planner package is optional for training
        return np.zeros((0, n, 2)), f"planner not available ({exc}); no QOPSO references"
    windows = []
    failures: list[str] = []
    for i in range(cfg.planner_maps):
        map_seed = cfg.planner_seed_base + 1000 * seed + i
        try:
            scenario = random_scenario(map_seed)
            result = plan(scenario, map_seed)
        except PlanningError as exc:  # a map without a path for some robot: skipped, counted, named
            failures.append(f"map seed {map_seed}: {exc}")
            continue
        for robot in result.robots:
            xy = robot.reference.xy
            if not np.all(np.isfinite(xy)) or xy.shape[0] < 2:
                continue
            if xy.shape[0] < n:
                xy = np.vstack([xy, np.repeat(xy[-1:], n - xy.shape[0], axis=0)])
            starts = list(range(0, xy.shape[0] - n + 1, cfg.steps))
            if starts[-1] != xy.shape[0] - n:
                starts.append(xy.shape[0] - n)
            windows.extend(xy[s:s + n] for s in starts)
    note = (f"{len(windows)} QOPSO reference windows from {cfg.planner_maps - len(failures)} of {cfg.planner_maps} "
            f"random maps")
    if failures:
        note += f"; {len(failures)} failed ({'; '.join(failures)})"
    return (np.array(windows) if windows else np.zeros((0, n, 2))), note
