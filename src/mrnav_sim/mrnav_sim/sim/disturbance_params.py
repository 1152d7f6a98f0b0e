"""The scenario's ``disturbances`` section as ROS 2 parameters of ``sim_node`` (a thin adapter).

Every key of the section (:mod:`mrnav_sim.sim.disturbances`) is a parameter
``disturbances.<key>`` (nested keys ``disturbances.odom_drift.position_m_per_sqrt_s``
and so on) whose default is the scenario's value, so the scenario sets the
disturbances and ``-p disturbances.wheel_noise:=0.05`` (or a params file)
overrides one of them. The values are validated by the same
:func:`mrnav_sim.sim.disturbances.parse_disturbances` as the scenario.
"""
from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from mrnav_sim.ros.ros_params import declare_number_tolerant
from mrnav_sim.sim.disturbances import DRIFT_KEYS, NOISE_KEYS, Disturbances, parse_disturbances

PREFIX = "disturbances"


def declare_disturbances(node: Node, scenario_value: Disturbances) -> Disturbances:
    """Declare the section's parameters with the scenario's values as defaults; return the validated section.

    Raises
    ------
    ValueError
        Listing every invalid value.
    """
    doc = scenario_value.as_dict()
    values: dict = {}
    for key, default in doc.items():
        if isinstance(default, dict):
            keys = DRIFT_KEYS if key == "odom_drift" else NOISE_KEYS
            values[key] = {k: _declare(node, f"{PREFIX}.{key}.{k}", float(default[k])) for k in keys}
        else:
            values[key] = _declare(node, f"{PREFIX}.{key}", default)
    cfg, problems = parse_disturbances(values, where=f"parameter {PREFIX}")
    # a misspelled key (-p disturbances.wheel_noize:=0.05) would otherwise be dropped without a word: rclpy keeps
    # overrides of undeclared parameters to itself (no public accessor)
    unknown = sorted(name for name in getattr(node, "_parameter_overrides", {})
                     if name.startswith(PREFIX + ".") and not node.has_parameter(name))
    problems = list(problems or []) + [f"{name}: no such parameter (the disturbance parameters: "
                                       f"{', '.join(_names(doc))})" for name in unknown]
    if cfg is None or unknown:
        raise ValueError("invalid disturbance parameters:\n" + "\n".join(f"  - {p}" for p in problems))
    return cfg


def _names(doc: dict) -> list:
    out = []
    for key, default in doc.items():
        keys = (DRIFT_KEYS if key == "odom_drift" else NOISE_KEYS) if isinstance(default, dict) else None
        out += [f"{PREFIX}.{key}.{k}" for k in keys] if keys else [f"{PREFIX}.{key}"]
    return out


def _declare(node: Node, name: str, default):
    descriptor = ParameterDescriptor(description="see mrnav_sim.sim.disturbances (default: the scenario's value)",
                                     read_only=True)  # read once at start-up, as every parameter of the graph
    value = declare_number_tolerant(node, name, default, descriptor)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if isinstance(default, list):
        value = [float(v) for v in value]
    return value
