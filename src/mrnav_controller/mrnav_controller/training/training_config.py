"""Schema of ``config/training.yaml``: every setting of the training pipeline in one frozen dataclass tree.

Pure Python, no ROS. Unknown keys are refused with a clear message.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from mrnav_sim.model.kinematics import RobotParams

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
            kwargs[key] = _build(_SECTIONS[key], value, key)
        else:
            kwargs[key] = value
    if "sample_time" in kwargs:
        kwargs["sample_time"] = float(kwargs["sample_time"])
    settings = TrainingSettings(**kwargs)
    _check_counts(settings)
    return settings


def _check_counts(settings: TrainingSettings) -> None:
    """Refuse counts the training cannot run with (before any data is generated), ValueError naming them."""
    t, d = settings.training, settings.dagger
    need = [("training.epochs", t.epochs, 1), ("training.batch_size", t.batch_size, 1),
            ("training.eval_every", t.eval_every, 1), ("training.lbfgs_iterations", t.lbfgs_iterations, 0),
            ("dagger.rounds", d.rounds, 0)]
    if isinstance(d.rounds, int) and d.rounds > 0:
        need += [("dagger.epochs", d.epochs, 1), ("dagger.paths", d.paths, 1)]
    bad = [f"{name} must be an integer >= {low}, got {value!r}" for name, value, low in need
           if isinstance(value, bool) or not isinstance(value, int) or value < low]
    if bad:
        raise ValueError("; ".join(bad))


def load_settings(path: str | Path) -> TrainingSettings:
    """Read ``training.yaml``; raises ValueError with a clear message for a missing or malformed file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot read training config {p}: {exc.strerror or exc}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"malformed YAML in {p}: {exc}") from None
    return parse_settings(doc)


def settings_document(settings: TrainingSettings) -> dict[str, Any]:
    """The settings as a plain JSON-able mapping (as written to the training report)."""
    return json.loads(json.dumps(dataclasses.asdict(settings)))


def settings_digest(settings: TrainingSettings) -> str:
    """First 16 hex digits of the SHA-256 of the settings (sorted-key JSON): the model file's
    ``training.settings_sha256_16``, which ties a model to the configuration that trained it."""
    return hashlib.sha256(json.dumps(settings_document(settings), sort_keys=True).encode()).hexdigest()[:16]
