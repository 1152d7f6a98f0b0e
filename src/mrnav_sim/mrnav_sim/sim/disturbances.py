"""Disturbances of real robots: actuator lag, wheel slip and noise, command latency and drops, odometry drift.

Pure numpy, no ROS. Vectorised over N robots, each robot with its own
parameters (the simulator gives all robots the scenario's values; training
draws them per path for domain randomisation). Time enters as ``dt`` [s].

The scenario section (a contract: checks and users write these keys; every
key is optional, everything is off by default)::

    disturbances:
      seed: 7                            # seed of every random draw below
      actuator_time_constant_s: 0.1      # first-order lag of each wheel speed [s]; 0: none
      wheel_accel_limit_mps2: 2.0        # limit of each wheel's rim acceleration [m/s^2]; 0: none
      wheel_noise: 0.05                  # random multiplicative error per wheel and step (fraction, sigma)
      wheel_slip_bias: [0.02, -0.01]     # constant multiplicative error, left and right (fraction)
      command_latency_steps: 1           # commands applied this many steps late
      command_drop_probability: 0.01     # a command is lost with this probability; the last one is held
      odom_drift: {position_m_per_sqrt_s: 0.002, yaw_rad_per_sqrt_s: 0.001}   # random walk of odometry
      odom_noise: {position_m: 0.002, yaw_rad: 0.002}                         # white noise of odometry
      correction_period_s: 5.0           # a localisation fix resets the drift every this many s; 0: none

What happens in one step, per robot (:class:`Actuators`, then :class:`Odometry`)
----------------------------------------------------------------------------------
1. *Drop*: with ``command_drop_probability`` the step's command never arrives
   and the robot keeps the last command it received (zero at the start).
2. *Latency*: the command received at step k drives the motors at step
   ``k + command_latency_steps`` (zero before the first one).
3. *Actuator*: each wheel rim speed ``w`` follows its target ``u`` with the
   exact discretisation of a first-order lag of time constant tau,
   ``w += (1 - exp(-dt / tau)) (u - w)``, its change per step limited to
   ``wheel_accel_limit_mps2 * dt``. ``w`` is what the wheel encoders
   measure (the odometry's twist, the controller's "measured" speeds).
4. *Slip and noise*: the ground moves as if the wheels turned at
   ``w (1 + bias + wheel_noise n)``, n ~ N(0, 1) per wheel and step.
5. *Odometry*: the published pose is the true pose plus a drift offset,
   a random walk in the map frame (``position_m_per_sqrt_s * sqrt(dt) n``
   per axis and step, ``yaw_rad_per_sqrt_s * sqrt(dt) n`` in yaw), plus white
   noise (``position_m``, ``yaw_rad`` sigmas) drawn anew every step. With
   ``correction_period_s`` > 0 the drift is reset to zero at every multiple
   of that period (a landmark or marker fix), so it stays bounded; the period
   is taken in whole steps, the nearest count but at least one (a period
   shorter than T fixes every step). The true
   pose stays with the simulator (collisions, metrics, ``ground_truth``).

Random draws come from two streams seeded by ``seed`` (actuators, odometry), so
turning odometry noise on does not change the wheel-noise sequence.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
import math
from typing import Any, Optional

import numpy as np
import yaml

from mrnav_sim.model.kinematics import wrap_angle
from mrnav_sim.model.text_file import read_text
from mrnav_sim.model.yaml_file import load_yaml, number_message

KEYS = ("seed", "actuator_time_constant_s", "wheel_accel_limit_mps2", "wheel_noise", "wheel_slip_bias",
        "command_latency_steps", "command_drop_probability", "odom_drift", "odom_noise", "correction_period_s")
MAX_TIME_CONSTANT_S = 5.0  # [s] the longest actuator lag a profile may ask for (beyond: milliseconds given for seconds)
MAX_LATENCY_STEPS = 50  # [steps] the longest command latency a profile may ask for (5 s at T = 0.1 s)
MAX_ODOM_POSITION_M = 1.0  # [m] (and m / sqrt(s)) an odometry noise or drift beyond it is centimetres given for metres
MAX_ODOM_YAW_RAD = 1.0  # [rad] (and rad / sqrt(s)) an odometry yaw noise or drift beyond it is degrees given
ODOM_UNITS = {"position_m": (MAX_ODOM_POSITION_M, "m", "centimetres or millimetres"),
              "yaw_rad": (MAX_ODOM_YAW_RAD, "rad", "degrees"),
              "position_m_per_sqrt_s": (MAX_ODOM_POSITION_M, "m/sqrt(s)", "centimetres or millimetres"),
              "yaw_rad_per_sqrt_s": (MAX_ODOM_YAW_RAD, "rad/sqrt(s)", "degrees")}
"""Per odometry key: (largest plausible value, unit, the unit slip a larger value suggests)."""
MAX_WHEEL_ACCEL = 100.0  # [m/s^2] a wheel acceleration limit beyond it (10 g) is cm/s^2 given for m/s^2
MAX_CORRECTION_PERIOD_S = 3600.0  # [s] a localisation fix rarer than hourly is milliseconds given for seconds
CAPPED = {
    "actuator_time_constant_s": (MAX_TIME_CONSTANT_S, "s", "not a wheel actuator's lag (it is in seconds, usually 0.02 "
                                 "to 0.3: milliseconds given?)"),
    "wheel_accel_limit_mps2": (MAX_WHEEL_ACCEL, "m/s^2", "not a wheel's acceleration (it is in m/s^2, usually 0.5 to 5: "
                               "cm/s^2 given?)"),
    "correction_period_s": (MAX_CORRECTION_PERIOD_S, "s", "too long between two fixes (it is in seconds, usually 1 to "
                            "60: milliseconds given?; 0: no fix)"),
}
"""Keys of non-negative numbers with a largest plausible value: (the cap, its unit, what a larger value means)."""
DRIFT_KEYS = ("position_m_per_sqrt_s", "yaw_rad_per_sqrt_s")
NOISE_KEYS = ("position_m", "yaw_rad")


@dataclass(frozen=True)
class OdomDrift:
    """Random-walk intensity of the odometry drift: [m / sqrt(s)] per axis and [rad / sqrt(s)]."""

    position_m_per_sqrt_s: float = 0.0
    yaw_rad_per_sqrt_s: float = 0.0


@dataclass(frozen=True)
class OdomNoise:
    """Standard deviation of the odometry's white noise: [m] per axis and [rad]."""

    position_m: float = 0.0
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class Disturbances:
    """The ``disturbances:`` section (see the module docstring for the meaning and units of each key)."""

    seed: int = 0
    actuator_time_constant_s: float = 0.0
    wheel_accel_limit_mps2: float = 0.0
    wheel_noise: float = 0.0
    wheel_slip_bias: tuple[float, float] = (0.0, 0.0)
    command_latency_steps: int = 0
    command_drop_probability: float = 0.0
    odom_drift: OdomDrift = field(default_factory=OdomDrift)
    odom_noise: OdomNoise = field(default_factory=OdomNoise)
    correction_period_s: float = 0.0

    @property
    def active(self) -> bool:
        """True if any disturbance is switched on."""
        return self.actuation_active or self.odometry_active

    @property
    def actuation_active(self) -> bool:
        return (self.actuator_time_constant_s > 0 or self.wheel_accel_limit_mps2 > 0 or self.wheel_noise > 0
                or any(b != 0 for b in self.wheel_slip_bias) or self.command_latency_steps > 0
                or self.command_drop_probability > 0)

    @property
    def odometry_active(self) -> bool:
        d, n = self.odom_drift, self.odom_noise
        return d.position_m_per_sqrt_s > 0 or d.yaw_rad_per_sqrt_s > 0 or n.position_m > 0 or n.yaw_rad > 0

    def as_dict(self) -> dict[str, Any]:
        """The section as plain YAML/JSON data (the scenario's key layout)."""
        doc = asdict(self)
        doc["wheel_slip_bias"] = list(self.wheel_slip_bias)
        return doc


NONE = Disturbances()
"""Every disturbance off: the ideal robot of Eqs. 1 to 3."""


def active_keys(section: dict[str, Any]) -> list[str]:
    """The keys of a ``disturbances:`` section (as ``Disturbances.as_dict``) that switch something on.

    A key counts when any number in its value is non-zero (``odom_drift: {position_m_per_sqrt_s: 0,
    yaw_rad_per_sqrt_s: 0}`` does not); ``seed`` never counts. Section order is kept.
    """
    def on(value: Any) -> bool:
        if isinstance(value, dict):
            return any(on(v) for v in value.values())
        if isinstance(value, (list, tuple)):
            return any(on(v) for v in value)
        return bool(value)
    return [k for k, v in section.items() if k != "seed" and on(v)]


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(float(value))


def parse_disturbances(doc: Any, where: str = "disturbances") -> tuple[Optional[Disturbances], list[str]]:
    """Validate a ``disturbances:`` mapping; returns ``(Disturbances or None, problems)``.

    Every problem is collected (one message each, naming the key); the result
    is None when there is any. ``None`` or an empty mapping means no disturbance.
    """
    problems: list[str] = []
    if doc is None:
        return NONE, problems
    if not isinstance(doc, dict):
        return None, [f"{where}: must be a mapping, got {type(doc).__name__}"]
    for key in doc:
        if key not in KEYS:
            problems.append(f"{where}: unknown key {key!r} (allowed: {', '.join(sorted(KEYS))})")

    def number(key: str, value: Any, lo: float = 0.0, hi: Optional[float] = None, label: Optional[str] = None
               ) -> Optional[float]:
        name = f"{where}.{label or key}"
        if not _is_number(value):
            problems.append(f"{name}: {number_message(value)}")
            return None
        x = float(value)
        if x < lo or (hi is not None and x > hi):
            bound = f">= {lo:g}" if hi is None else f"in [{lo:g}, {hi:g}]"
            # a fraction's bound (hi <= 1) broken by a value a percentage would be: say so, with the fraction
            hint = f" (percent given for a fraction? {x:g} % is {x / 100:g})" if hi is not None and hi <= 1 \
                and 1 < x <= 100 else ""
            problems.append(f"{name}: must be {bound}, got {x:g}{hint}")
            return None
        return x

    def integer(key: str, value: Any, hi: Optional[int] = None) -> Optional[int]:
        if isinstance(value, bool) or not isinstance(value, int) or value < 0 or (hi is not None and value > hi):
            bound = ">= 0" if hi is None else f"in [0, {hi}]"
            problems.append(f"{where}.{key}: must be an integer {bound}, got {value!r}")
            return None
        return int(value)

    def sub(key: str, value: Any, keys: tuple[str, ...], cls: type) -> Optional[Any]:
        if not isinstance(value, dict):
            problems.append(f"{where}.{key}: must be a mapping with {', '.join(keys)}, got {value!r}")
            return None
        for k in value:
            if k not in keys:
                problems.append(f"{where}.{key}: unknown key {k!r} (allowed: {', '.join(keys)})")
        vals = {k: number(k, value[k], label=f"{key}.{k}") for k in keys if k in value}
        for k, v in vals.items():  # a value in centimetres or degrees: the robot is lost within seconds
            limit, unit, slip = ODOM_UNITS[k]
            if v is not None and v > limit:
                problems.append(f"{where}.{key}.{k}: {v:g} {unit} is more than {limit:g} {unit} for odometry "
                                f"({slip} given?)")
                vals[k] = None
        if any(v is None for v in vals.values()):
            return None
        return cls(**vals)

    values: dict[str, Any] = {}
    for key, value in doc.items():
        if key == "seed":
            values[key] = integer(key, value)
        elif key == "command_latency_steps":  # (the controllers' predictor runs this many steps ahead every step)
            values[key] = integer(key, value, MAX_LATENCY_STEPS)
        elif key in CAPPED:  # a value beyond the cap is in another unit
            limit, unit, what = CAPPED[key]
            values[key] = number(key, value)
            if values[key] is not None and values[key] > limit:
                problems.append(f"{where}.{key}: {values[key]:g} {unit} is more than {limit:g} {unit}, {what}")
                values[key] = None
        elif key == "wheel_noise":
            values[key] = number(key, value, 0.0, 0.5)
        elif key == "command_drop_probability":
            values[key] = number(key, value, 0.0, 0.99)
        elif key == "wheel_slip_bias":
            if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(_is_number(v) for v in value):
                problems.append(f"{where}.wheel_slip_bias: must be a list [left, right] of finite fractions, "
                                f"got {value!r}")
                values[key] = None
            elif any(abs(float(v)) > 0.5 for v in value):
                hint = " (percent given for fractions? 2 % is 0.02)" if all(abs(float(v)) <= 100 for v in value) \
                    and any(abs(float(v)) > 1 for v in value) else ""
                problems.append(f"{where}.wheel_slip_bias: fractions must lie in [-0.5, 0.5], got {list(value)}{hint}")
                values[key] = None
            else:
                values[key] = (float(value[0]), float(value[1]))
        elif key == "odom_drift":
            values[key] = sub(key, value, DRIFT_KEYS, OdomDrift)
        elif key == "odom_noise":
            values[key] = sub(key, value, NOISE_KEYS, OdomNoise)
    if problems or any(v is None for v in values.values()):
        return None, problems
    return Disturbances(**values), problems


def _per_robot(value: Any, n: int, dtype=float) -> np.ndarray:
    """``value`` (a scalar or an (N,) array) as an (N,) array of ``dtype``."""
    return np.broadcast_to(np.asarray(value, dtype=dtype), (n,)).copy()


class Actuators:
    """Drop, latency, first-order lag, acceleration limit, slip and noise of N robots' wheels (steps 1 to 4).

    Parameters (each a scalar for all robots or an (N,) array; ``bias`` (2,) or (N, 2))
    ----------
    n : number of robots
    dt : sample time [s]
    time_constant : first-order lag tau [s]; 0: none
    accel_limit : wheel rim acceleration limit [m/s^2]; 0: none
    noise : multiplicative noise sigma per wheel and step (fraction)
    bias : constant multiplicative error ``[left, right]`` (fraction)
    latency : steps between reception and application (integers >= 0)
    drop : probability that a step's command is lost
    rng : numpy Generator of the noise and drops
    """

    def __init__(self, n: int, dt: float, time_constant=0.0, accel_limit=0.0, noise=0.0, bias=(0.0, 0.0),
                 latency=0, drop=0.0, rng: Optional[np.random.Generator] = None) -> None:
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        self.n, self.dt = n, float(dt)
        tau = _per_robot(time_constant, n)
        self.lagged = tau > 0
        self.lag_gain = np.where(self.lagged, -np.expm1(-self.dt / np.where(self.lagged, tau, 1.0)), 1.0)
        accel = _per_robot(accel_limit, n)
        self.max_change = np.where(accel > 0, accel * self.dt, np.inf)
        self.noise = _per_robot(noise, n)
        self.bias = np.broadcast_to(np.asarray(bias, dtype=float), (n, 2)).copy()
        self.latency = _per_robot(latency, n, int)
        self.drop = _per_robot(drop, n)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.history = np.zeros((int(self.latency.max(initial=0)) + 1, n, 2))  # row 0: received this step
        self.received = np.zeros((n, 2))
        self.wheels = np.zeros((n, 2))
        self._rows = np.arange(n)

    @classmethod
    def from_config(cls, cfg: Disturbances, n: int, dt: float) -> "Actuators":
        """All ``n`` robots with the section's values, seeded by ``cfg.seed``."""
        return cls(n, dt, cfg.actuator_time_constant_s, cfg.wheel_accel_limit_mps2, cfg.wheel_noise,
                   cfg.wheel_slip_bias, cfg.command_latency_steps, cfg.command_drop_probability,
                   np.random.default_rng([cfg.seed, 1]))

    def apply(self, commands: np.ndarray) -> np.ndarray:
        """One step: commands (N, 2) [m/s] of this step -> ground speeds (N, 2) [m/s] moving the robots.

        After the call :attr:`wheels` holds the wheel rim speeds the encoders measure (N, 2) [m/s].
        """
        cmds = np.asarray(commands, dtype=float).reshape(self.n, 2)
        dropped = self.rng.random(self.n) < self.drop
        self.received = np.where(dropped[:, None], self.received, cmds)
        if self.history.shape[0] > 1:
            self.history[1:] = self.history[:-1].copy()
        self.history[0] = self.received
        target = self.history[self.latency, self._rows]
        lagged = np.where(self.lagged[:, None], self.wheels + self.lag_gain[:, None] * (target - self.wheels), target)
        limit = self.max_change[:, None]
        self.wheels = np.where(np.isfinite(limit), self.wheels + np.clip(lagged - self.wheels, -limit, limit), lagged)
        slip = 1.0 + self.bias + self.noise[:, None] * self.rng.standard_normal((self.n, 2))
        return self.wheels * slip

    def twist_variance(self, wheel_base: float) -> np.ndarray:
        """(N, 2) variance [(m/s)^2, (rad/s)^2] of the encoders' linear speed and yaw rate (from :attr:`wheels`)
        about the ground's, as the wheel noise makes it: ``sigma^2 (w_l^2 + w_r^2) / 4`` and
        ``sigma^2 (w_l^2 + w_r^2) / b^2`` (b the wheel base [m]). The slip bias, a constant error a calibration
        takes out, is not part of it."""
        power = self.noise ** 2 * np.einsum("ij,ij->i", self.wheels, self.wheels)
        return np.column_stack([0.25 * power, power / wheel_base ** 2])


class Odometry:
    """Drifting, noisy pose estimate of N robots with optional periodic correction (step 5).

    Parameters (scalars or (N,) arrays)
    ----------
    n, dt : number of robots, sample time [s]
    drift_position : random walk [m / sqrt(s)] per axis; drift_yaw [rad / sqrt(s)]
    noise_position : white noise sigma [m] per axis; noise_yaw [rad]
    correction_period : a fix resets the drift every this many seconds [s]; 0: never
    rng : numpy Generator
    """

    def __init__(self, n: int, dt: float, drift_position=0.0, drift_yaw=0.0, noise_position=0.0, noise_yaw=0.0,
                 correction_period: float = 0.0, rng: Optional[np.random.Generator] = None) -> None:
        self.n, self.dt = n, float(dt)
        sq = math.sqrt(self.dt)
        self.walk = np.column_stack([_per_robot(drift_position, n) * sq, _per_robot(drift_position, n) * sq,
                                     _per_robot(drift_yaw, n) * sq])
        self.white = np.column_stack([_per_robot(noise_position, n), _per_robot(noise_position, n),
                                      _per_robot(noise_yaw, n)])
        # whole steps, the nearest count (0.15 s at T = 0.1 s is 1.4999... steps: 2) but at least one (a period
        # under T/2 rounded to 0, "never", and turned the fix off)
        self.fix_every = max(1, int(math.floor(correction_period / self.dt + 0.5 + 1e-9))) if correction_period > 0 \
            else 0
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.drift = np.zeros((n, 3))
        self.k = 0

    @classmethod
    def from_config(cls, cfg: Disturbances, n: int, dt: float) -> "Odometry":
        return cls(n, dt, cfg.odom_drift.position_m_per_sqrt_s, cfg.odom_drift.yaw_rad_per_sqrt_s,
                   cfg.odom_noise.position_m, cfg.odom_noise.yaw_rad, cfg.correction_period_s,
                   np.random.default_rng([cfg.seed, 2]))

    def observe(self, true_poses: np.ndarray) -> np.ndarray:
        """Advance one step and return the estimate (N, 3) [m, m, rad] of the new true poses (N, 3)."""
        self.k += 1
        self.drift += self.walk * self.rng.standard_normal((self.n, 3))
        if self.fix_every and self.k % self.fix_every == 0:
            self.drift[:] = 0.0
        est = np.asarray(true_poses, dtype=float) + self.drift + self.white * self.rng.standard_normal((self.n, 3))
        est[:, 2] = wrap_angle(est[:, 2])
        return est


    def pose_variance(self) -> np.ndarray:
        """(N, 3) variance [m^2, m^2, rad^2] of the latest estimate's error along x, y and yaw, as the model makes
        it: the white noise's plus the random walk's since the last fix (or the start). The covariance diagonal
        the odometry message carries."""
        steps = self.k % self.fix_every if self.fix_every else self.k
        return self.white ** 2 + steps * self.walk ** 2


def drift_of(estimate: np.ndarray, true_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and absolute yaw [rad] difference between estimated and true poses, (K,) each."""
    d = np.asarray(estimate, dtype=float) - np.asarray(true_poses, dtype=float)
    return np.hypot(d[..., 0], d[..., 1]), np.abs(wrap_angle(d[..., 2]))


def load_disturbances(path: str) -> Disturbances:
    """Read a YAML file holding the section (``disturbances:`` at the top, alone, or its keys directly).

    Raises
    ------
    ValueError
        For a missing, unreadable or malformed file, one that holds no disturbance (empty) or other top-level keys
        beside the section, or any invalid key (every problem listed).
    """
    text, problem = read_text(path)
    if problem:
        raise ValueError(f"invalid disturbances file {path}: {problem}")
    try:
        doc = load_yaml(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"invalid disturbances file {path}: malformed YAML: {exc}") from None
    if isinstance(doc, dict) and "disturbances" in doc:
        others = sorted(map(str, set(doc) - {"disturbances"}))
        if others:  # a file with the section holds it alone (its keys directly is the other form)
            raise ValueError(f"invalid disturbances file {path}: unknown top-level key(s) {', '.join(others)} beside "
                             f"'disturbances' (the file holds the section alone, or its keys directly)")
        doc = doc["disturbances"]
    elif isinstance(doc, dict) and {"workspace", "robots"} <= set(doc):  # a scenario without the section
        raise ValueError(f"invalid disturbances file {path}: it is a scenario (workspace, robots) with no "
                         f"'disturbances:' section; give a profile (config/disturbances/) or add the section")
    if doc is None or doc == {}:  # a profile asked for by name that asks for nothing is a mistake, not "none"
        raise ValueError(f"invalid disturbances file {path}: it holds no disturbance (an empty file or section); "
                         f"give at least one key (allowed: {', '.join(sorted(KEYS))}), or run without it")
    cfg, problems = parse_disturbances(doc)
    if cfg is None:
        raise ValueError(f"invalid disturbances file {path}:\n" + "\n".join(f"  - {p}" for p in problems))
    return cfg
