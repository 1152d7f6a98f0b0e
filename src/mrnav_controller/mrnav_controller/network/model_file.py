"""The MERNN model file: a versioned, self-describing JSON document, and its checked loading.

Pure Python + numpy, no ROS.

Format (``format: "mrnav-mernn"``, ``version: 1``)::

    {
      "format": "mrnav-mernn", "version": 1,
      "network": {"n_inputs": I, "n_hidden": J, "alpha": a, "beta": b},
      "inputs": {"layout": "ik", "features": [...names...], "scale": [...I...], "clip": 5.0},
      "robot": {"wheel_base": 0.2, "max_wheel_speed": 1.0, "sample_time": 0.1},
      "weights": {"UH": [[...]], "UC": [[...]], "b_h": [...], "VO": [[...]], "b_o": [...]},
      "training": {...free-form summary...}
    }

Weights are stored as JSON numbers with full double precision (``repr``), so
a save/load round trip is exact. :func:`load_model` checks every field and
raises :class:`ModelError` with one clear message per problem; it never lets
a JSON or numpy exception escape.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.model.text_file import read_text

from mrnav_controller.network.features import LAYOUTS
from mrnav_controller.network.mernn import MernnPolicy, MernnWeights, PARAM_NAMES

FORMAT = "mrnav-mernn"
VERSION = 1
DEFAULT_MODEL_NAME = "mernn_default.json"


def default_model_path() -> Path:
    """The shipped default model: ``src/mrnav_controller/models/`` in the source tree (editable install),
    else ``<prefix>/share/mrnav_controller/models/`` (installed with setup.py data_files)."""
    source = Path(__file__).resolve().parents[2] / "models" / DEFAULT_MODEL_NAME
    if source.is_file():
        return source
    try:  # a colcon / ament install: the package's share directory
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            return Path(get_package_share_directory("mrnav_controller")) / "models" / DEFAULT_MODEL_NAME
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    import sys

    return Path(sys.prefix) / "share" / "mrnav_controller" / "models" / DEFAULT_MODEL_NAME


class ModelError(ValueError):
    """A model file that cannot be used (missing, corrupt, or made for another robot)."""

    def __init__(self, source: str, problems: list[str]):
        self.source = source
        self.problems = list(problems)
        lines = "; ".join(self.problems)
        super().__init__(f"cannot use MERNN model {source}: {lines}")


@dataclass(frozen=True)
class MernnModel:
    """A trained network with everything needed to use it.

    Attributes
    ----------
    weights : MernnWeights
    layout : str
        Input layout name (a key of :data:`mrnav_controller.network.features.LAYOUTS`).
    input_scale : (I,) array
        Normalisation scales of the inputs (physical unit per network unit).
    input_clip : float
        Clip of the normalised inputs.
    wheel_base : float
        Wheel base the model was trained for [m].
    max_wheel_speed : float
        Wheel rim speed limit and output scale [m/s].
    sample_time : float
        Control sample time T it was trained for [s].
    training : dict
        Free-form training summary (seed, epochs, final cost...).
    """

    weights: MernnWeights
    layout: str
    input_scale: np.ndarray
    input_clip: float
    wheel_base: float
    max_wheel_speed: float
    sample_time: float
    training: dict = field(default_factory=dict)

    def policy(self) -> MernnPolicy:
        """The policy object of this model."""
        return MernnPolicy(self.weights, self.input_scale, self.input_clip, self.max_wheel_speed)

    def check_robot(self, params: RobotParams, sample_time: Optional[float] = None, source: str = "<model>") -> None:
        """Raise :class:`ModelError` unless the model was trained for these robot parameters (and this sample time
        [s], when given)."""
        problems = []
        wanted = [("wheel_base", self.wheel_base, params.wheel_base),
                  ("max_wheel_speed", self.max_wheel_speed, params.max_wheel_speed)]
        if sample_time is not None:
            wanted.append(("sample_time", self.sample_time, sample_time))
        for name, have, want in wanted:
            if not math.isclose(have, want, rel_tol=1e-6, abs_tol=1e-12):
                problems.append(f"trained for {name} = {have:g} but the robot has {want:g}")
        if problems:
            raise ModelError(source, problems)

    def to_document(self) -> dict[str, Any]:
        """The JSON document of this model."""
        w = self.weights
        return {
            "format": FORMAT,
            "version": VERSION,
            "network": {"n_inputs": w.n_inputs, "n_hidden": w.n_hidden, "alpha": w.alpha, "beta": w.beta},
            "inputs": {"layout": self.layout, "features": list(LAYOUTS[self.layout]),
                       "scale": [float(x) for x in self.input_scale], "clip": float(self.input_clip)},
            "robot": {"wheel_base": self.wheel_base, "max_wheel_speed": self.max_wheel_speed,
                      "sample_time": self.sample_time},
            "weights": {name: np.asarray(getattr(w, name)).tolist() for name in PARAM_NAMES},
            "training": self.training,
        }


def save_model(model: MernnModel, path: str | Path) -> None:
    """Write ``model`` as JSON to ``path`` (parent directories created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(model.to_document(), indent=1) + "\n", encoding="utf-8")


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(float(value))


def _array(doc: dict, name: str, shape: tuple[int, ...], problems: list[str]) -> np.ndarray | None:
    raw = doc.get(name)
    if raw is None:
        problems.append(f"weights.{name} is missing")
        return None
    try:
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"weights.{name} is not an array of numbers")
        return None
    if arr.shape != shape:
        problems.append(f"weights.{name} has shape {arr.shape}, expected {shape}")
        return None
    if not np.all(np.isfinite(arr)):
        problems.append(f"weights.{name} contains NaN or infinite values")
        return None
    return arr


def parse_model(doc: Any, source: str = "<memory>") -> MernnModel:
    """Validate a parsed model document; raise :class:`ModelError` listing every problem."""
    if not isinstance(doc, dict):
        raise ModelError(source, [f"top level must be a JSON object, got {type(doc).__name__}"])
    if doc.get("format") != FORMAT:
        raise ModelError(source, [f"not a MERNN model file (format {doc.get('format')!r}, expected {FORMAT!r})"])
    if doc.get("version") != VERSION:
        raise ModelError(source, [f"unsupported model version {doc.get('version')!r} (this code reads {VERSION})"])
    problems: list[str] = []
    sections = {}
    for key in ("network", "inputs", "robot", "weights"):
        value = doc.get(key)
        if not isinstance(value, dict):
            problems.append(f"section {key!r} is missing or not an object")
        sections[key] = value if isinstance(value, dict) else {}
    if problems:
        raise ModelError(source, problems)
    net, inp, rob, wts = sections["network"], sections["inputs"], sections["robot"], sections["weights"]

    n_in, n_hid = net.get("n_inputs"), net.get("n_hidden")
    for name, value in (("n_inputs", n_in), ("n_hidden", n_hid)):
        if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
            problems.append(f"network.{name} must be a positive integer, got {value!r}")
    for name in ("alpha", "beta"):
        value = net.get(name)
        if not _number(value) or not 0.0 < float(value) < 1.0:
            problems.append(f"network.{name} must be a number in (0, 1), got {value!r}")

    layout = inp.get("layout")
    if layout not in LAYOUTS:
        problems.append(f"inputs.layout {layout!r} is unknown (known: {', '.join(LAYOUTS)})")
    else:
        if inp.get("features") != list(LAYOUTS[layout]):
            problems.append(f"inputs.features {inp.get('features')!r} do not match layout {layout!r} "
                            f"{list(LAYOUTS[layout])}")
        if isinstance(n_in, int) and len(LAYOUTS[layout]) != n_in:
            problems.append(f"layout {layout!r} has {len(LAYOUTS[layout])} inputs but network.n_inputs is {n_in}")
    scale = inp.get("scale")
    if not isinstance(scale, list) or not all(_number(s) and s > 0 for s in scale) or \
            (isinstance(n_in, int) and len(scale) != n_in):
        problems.append(f"inputs.scale must be {n_in} positive numbers, got {scale!r}")
    clip = inp.get("clip")
    if not _number(clip) or clip <= 0:
        problems.append(f"inputs.clip must be a positive number, got {clip!r}")

    for name in ("wheel_base", "max_wheel_speed", "sample_time"):
        value = rob.get(name)
        if not _number(value) or value <= 0:
            problems.append(f"robot.{name} must be a positive number, got {value!r}")

    arrays = {}
    if isinstance(n_in, int) and isinstance(n_hid, int) and n_in > 0 and n_hid > 0:
        shapes = {"UH": (n_hid, n_in), "UC": (n_hid, n_hid), "b_h": (n_hid,), "VO": (2, n_hid), "b_o": (2,)}
        for name, shape in shapes.items():
            arrays[name] = _array(wts, name, shape, problems)
    if problems:
        raise ModelError(source, problems)
    weights = MernnWeights(alpha=float(net["alpha"]), beta=float(net["beta"]), **arrays)
    training = doc.get("training") if isinstance(doc.get("training"), dict) else {}
    return MernnModel(weights=weights, layout=layout, input_scale=np.array(scale, dtype=float),
                      input_clip=float(clip), wheel_base=float(rob["wheel_base"]),
                      max_wheel_speed=float(rob["max_wheel_speed"]), sample_time=float(rob["sample_time"]),
                      training=training)


def load_model(path: str | Path | None = None, params: RobotParams | None = None,
               sample_time: float | None = None) -> MernnModel:
    """Read, validate and (optionally) check a model against a robot.

    Parameters
    ----------
    path : path or None
        Model file; None or "" is the shipped default model.
    params, sample_time : optional
        When given, the model must have been trained for this wheel base and
        speed limit [m, m/s] (``params``) and this sample time [s].

    Raises
    ------
    ModelError
        For a missing, unreadable, corrupt or mismatched file.
    """
    p = Path(path) if path else default_model_path()
    source = str(p)
    text, problem = read_text(p)
    if problem:
        raise ModelError(source, [problem])
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError(source, [f"corrupt JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"]) from None
    except RecursionError:  # (thousands of nested objects: no model file looks like that)
        raise ModelError(source, ["corrupt JSON: nested too deeply"]) from None
    model = parse_model(doc, source)
    if params is not None:
        model.check_robot(params, sample_time, source)
    return model
