"""Schema of ``config/training.yaml``: every setting of the training pipeline in one frozen dataclass tree.

Pure Python, no ROS. Unknown keys are refused with a clear message.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.model.scenario import robot_unit_problems
from mrnav_sim.model.yaml_file import load_yaml, text_number_hint

from mrnav_controller.training.dataset import DatasetConfig
from mrnav_controller.network.features import LAYOUTS
from mrnav_controller.training.randomisation import RandomisationConfig
from mrnav_controller.training.trainer import TrainConfig


@dataclass(frozen=True)
class NetworkConfig:
    """Network shape and input layout.

    ``error_scale_m`` [m] and ``error_scale_rad`` [rad] normalise the Eq. 6
    errors; normalised inputs are clipped to ``input_clip``.
    """

    layout: str = "ik_errors"
    hidden: int = 15
    alpha: float = 0.5
    beta: float = 0.5
    error_scale_m: float = 0.05
    error_scale_rad: float = 0.5
    input_clip: float = 5.0
    init_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise ValueError(f"network.layout must be one of {', '.join(LAYOUTS)}, got {self.layout!r}")
        if not (isinstance(self.hidden, int) and self.hidden > 0):
            raise ValueError(f"network.hidden must be a positive integer, got {self.hidden!r}")


@dataclass(frozen=True)
class TeacherConfig:
    """Teacher law gains: ``gain`` [1/s], ``lookahead`` [m] (see :mod:`mrnav_controller.training.teacher`)."""

    gain: float = 2.0
    lookahead: float = 0.1


@dataclass(frozen=True)
class DaggerConfig:
    """Data aggregation rounds: roll out the network on ``paths`` new references, relabel by the teacher,
    add them to the data and train ``epochs`` more epochs at ``lr_factor`` times the learning rate.
    ``rounds: 0`` disables it. L-BFGS (if configured) runs after the last round only."""

    rounds: int = 0
    paths: int = 400
    epochs: int = 100
    lr_factor: float = 0.3


@dataclass(frozen=True)
class EvalConfig:
    """Held-out closed-loop evaluation on ``paths`` unseen random references (own random stream)."""

    paths: int = 40
    offset: tuple[float, float, float] = (0.1, -0.1, 0.2)
    wheel_noise: float = 0.05


@dataclass(frozen=True)
class TrainingSettings:
    """The whole ``training.yaml``."""

    seed: int = 1
    sample_time: float = 0.1
    robot: RobotParams = field(default_factory=RobotParams)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    teacher: TeacherConfig = field(default_factory=TeacherConfig)
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    training: TrainConfig = field(default_factory=TrainConfig)
    dagger: DaggerConfig = field(default_factory=DaggerConfig)
    evaluation: EvalConfig = field(default_factory=EvalConfig)
    randomisation: RandomisationConfig = field(default_factory=RandomisationConfig)

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")


_SECTIONS = {"robot": RobotParams, "network": NetworkConfig, "teacher": TeacherConfig, "dataset": DatasetConfig,
             "training": TrainConfig, "dagger": DaggerConfig, "evaluation": EvalConfig,
             "randomisation": RandomisationConfig}


def _build(cls: type, values: Any, where: str) -> Any:
    if values is None:
        return cls()
    if not isinstance(values, dict):
        raise ValueError(f"{where}: must be a mapping, got {type(values).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(known))})")
    converted = {}
    for key, value in values.items():
        default = getattr(cls(), key) if key in known else None
        if isinstance(default, tuple) and isinstance(value, list):
            value = tuple(value)
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        converted[key] = value
    return cls(**converted)


def parse_settings(doc: Any) -> TrainingSettings:
    """Build :class:`TrainingSettings` from a parsed YAML mapping (missing keys take the defaults)."""
    if doc is None:
        doc = {}
    if not isinstance(doc, dict):
        raise ValueError(f"training config must be a mapping, got {type(doc).__name__}")
    top = {f.name for f in fields(TrainingSettings)}
    unknown = sorted(set(doc) - top)
    if unknown:
        raise ValueError(f"training config: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(top))})")
    kwargs: dict[str, Any] = {}
    for key, value in doc.items():
        if key in _SECTIONS:
            try:
                kwargs[key] = _build(_SECTIONS[key], value, key)
            except TypeError as exc:  # (a section's own check met a value of another type)
                raise ValueError(f"{key}: a value of the wrong type ({exc})") from None
        else:
            kwargs[key] = value
    if isinstance(kwargs.get("sample_time"), int) and not isinstance(kwargs["sample_time"], bool):
        kwargs["sample_time"] = float(kwargs["sample_time"])
    settings = TrainingSettings(**kwargs)
    _check_counts(settings)
    return settings


def _check_counts(settings: TrainingSettings) -> None:
    """Refuse settings the training cannot run with, before any data is generated: ValueError naming every one.

    Each value must have its default's type (an integer where the default is one, a finite number, a list of as
    many finite numbers); then counts, rates and ranges must make sense (:func:`_range_problems`)."""
    bad = _type_problems(settings)
    if not bad:  # (the ranges are read only from values of the right types)
        bad = _range_problems(settings)
    if bad:
        raise ValueError("; ".join(bad))


def _is_number(value: Any) -> bool:
    try:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        return False


def _type_problems(settings: TrainingSettings) -> list[str]:
    """Values of another type than their default's (``section.key must be ..., got ...``)."""
    out: list[str] = []
    def typed(name: str, value: Any, what: str) -> str:  # a number written as text is said so
        hint = text_number_hint(value)
        return f"{name}: {hint}" if hint else f"{name} must be {what}, got {value!r}"

    if not _is_number(settings.sample_time):
        out.append(typed("sample_time", settings.sample_time, "a finite number"))
    for section in _SECTIONS:
        obj, ref = getattr(settings, section), _SECTIONS[section]()
        for f in fields(obj):
            value, default, name = getattr(obj, f.name), getattr(ref, f.name), f"{section}.{f.name}"
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    out.append(f"{name} must be true or false, got {value!r}")
            elif isinstance(default, int):
                if isinstance(value, bool) or not isinstance(value, int):
                    out.append(typed(name, value, "an integer"))
            elif isinstance(default, float):
                if not _is_number(value):
                    out.append(typed(name, value, "a finite number"))
            elif isinstance(default, tuple):
                if not (isinstance(value, tuple) and len(value) == len(default) and all(map(_is_number, value))):
                    shown = list(value) if isinstance(value, tuple) else value
                    out.append(f"{name} must be a list of {len(default)} finite numbers, got {shown!r}")
    return out


def _range_problems(settings: TrainingSettings) -> list[str]:
    """Counts, rates and ranges the pipeline cannot run with (values already of the right types)."""
    t, d, ds, n, ev, te = (settings.training, settings.dagger, settings.dataset, settings.network, settings.evaluation,
                           settings.teacher)
    out: list[str] = []
    need = [("training.epochs", t.epochs, 1), ("training.batch_size", t.batch_size, 1),
            ("training.eval_every", t.eval_every, 1), ("training.lbfgs_iterations", t.lbfgs_iterations, 0),
            ("dagger.rounds", d.rounds, 0), ("dataset.n_paths", ds.n_paths, 1), ("dataset.steps", ds.steps, 2),
            ("dataset.planner_maps", ds.planner_maps, 0), ("evaluation.paths", ev.paths, 1)]
    if d.rounds > 0:
        need += [("dagger.epochs", d.epochs, 1), ("dagger.paths", d.paths, 1)]
    out += [f"{name} must be an integer >= {low}, got {value!r}" for name, value, low in need if value < low]
    positive = [("sample_time", settings.sample_time), ("training.lr", t.lr), ("training.lr_final", t.lr_final),
                ("training.eps", t.eps), ("dagger.lr_factor", d.lr_factor), ("teacher.gain", te.gain),
                ("dataset.speed_min", ds.speed_min), ("dataset.knot_spacing", ds.knot_spacing),
                ("dataset.wheel_speed_margin", ds.wheel_speed_margin), ("network.error_scale_m", n.error_scale_m),
                ("network.error_scale_rad", n.error_scale_rad), ("network.input_clip", n.input_clip),
                ("network.init_scale", n.init_scale)]
    out += [f"{name} must be > 0, got {value!r}" for name, value in positive if value <= 0]
    non_negative = [("teacher.lookahead", te.lookahead), ("dataset.curvature_min", ds.curvature_min),
                    ("dataset.offset_small_xy", ds.offset_small_xy), ("dataset.offset_small_yaw", ds.offset_small_yaw),
                    ("dataset.offset_large_xy", ds.offset_large_xy), ("dataset.offset_large_yaw", ds.offset_large_yaw),
                    ("dataset.wheel_noise_max", ds.wheel_noise_max), ("evaluation.wheel_noise", ev.wheel_noise)]
    out += [f"{name} must be >= 0, got {value!r}" for name, value in non_negative if value < 0]
    for name, value in (("dataset.from_rest_fraction", ds.from_rest_fraction),
                        ("dataset.graph_fraction", ds.graph_fraction),
                        ("dataset.stop_and_go_fraction", ds.stop_and_go_fraction),
                        ("dataset.wheel_speed_margin", ds.wheel_speed_margin)):
        if not 0.0 <= value <= 1.0:
            out.append(f"{name} must be in [0, 1], got {value!r}")
    for name, value in (("network.alpha", n.alpha), ("network.beta", n.beta)):
        if not 0.0 < value < 1.0:
            out.append(f"{name} must be in (0, 1), got {value!r}")
    for name, lo, hi in (("dataset.speed_min, speed_max", ds.speed_min, ds.speed_max),
                         ("dataset.curvature_min, curvature_max", ds.curvature_min, ds.curvature_max),
                         ("dataset.stop_wait_s", *ds.stop_wait_s),
                         ("dataset.stop_speed_factor", *ds.stop_speed_factor)):
        if lo > hi or lo < 0:
            out.append(f"{name} must be 0 <= low <= high, got [{lo!r}, {hi!r}]")
    out += robot_unit_problems(settings.robot)  # (as the scenario refuses them: no scenario could use the model)
    if any(f < 0 for f in ds.offset_fractions) or abs(sum(ds.offset_fractions) - 1.0) > 1e-9:
        out.append(f"dataset.offset_fractions must be three fractions >= 0 that sum to 1, "
                   f"got {list(ds.offset_fractions)}")
    return out


def load_settings(path: str | Path) -> TrainingSettings:
    """Read ``training.yaml``; raises ValueError with a clear message for a missing or malformed file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot read training config {p}: {exc.strerror or exc}") from None
    try:
        doc = load_yaml(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"malformed YAML in {p}: {exc}") from None
    try:
        return parse_settings(doc)
    except ValueError as exc:  # every problem found, one a line, under the file's name
        problems = str(exc).split("; ")
        raise ValueError(f"invalid training config {p}:\n" + "\n".join(f"  - {q}" for q in problems)) from None


def settings_document(settings: TrainingSettings) -> dict[str, Any]:
    """The settings as a plain JSON-able mapping (as written to the training report)."""
    return json.loads(json.dumps(dataclasses.asdict(settings)))


def settings_digest(settings: TrainingSettings) -> str:
    """First 16 hex digits of the SHA-256 of the settings (sorted-key JSON): the model file's
    ``training.settings_sha256_16``, which ties a model to the configuration that trained it."""
    return hashlib.sha256(json.dumps(settings_document(settings), sort_keys=True).encode()).hexdigest()[:16]
