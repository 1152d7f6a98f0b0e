"""Declare a config dataclass (see :mod:`mrnav_sim.model.config_schema`) as ROS 2 parameters of a node."""
from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

T = TypeVar("T")


def declare_config(node: Node, cls: type[T]) -> T:
    """Declare every field of ``cls`` as a parameter of ``node`` and return the validated config.

    The parameter's type is the type of the field's default; its descriptor
    carries the field's description and unit and is read-only (the node reads its
    parameters once, at start-up; a launch or ``--ros-args -p`` sets them). ``use_sim_time`` is declared by
    rclpy itself and is not part of the schema.

    Raises
    ------
    ValueError
        When a value is of the wrong type or fails the dataclass validation.
    """
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        meta = f.metadata or {}
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        unit = meta.get("unit", "")
        text = meta.get("description", "") + (f" [{unit}]" if unit else "")
        choices = meta.get("choices", ())
        if choices:
            text += f" (one of: {', '.join(choices)})"
        # read once at start-up into the config: read-only, so that ros2 param set is refused rather than
        # answered "successful" with no effect
        value = declare_number_tolerant(node, f.name, default, ParameterDescriptor(description=text, read_only=True))
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not type(default):
            raise ValueError(f"parameter {f.name!r} must be {type(default).__name__}, got {value!r}")
        values[f.name] = value
    return cls(**values)


def declare_number_tolerant(node: Node, name: str, default: Any, descriptor: ParameterDescriptor) -> Any:
    """Declare ``name`` with ``default`` and return its value; a float parameter given an integer (``-p x:=2`` for
    ``2.0``, the commonest slip on a ROS command line) is taken as that float. rclpy refused it with an
    InvalidParameterTypeException that ended the node in a traceback; any other type is a ValueError naming the
    parameter (the nodes say it in one line and exit 2)."""
    from rclpy.exceptions import InvalidParameterTypeException

    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        loose = ParameterDescriptor(description=descriptor.description, read_only=descriptor.read_only,
                                    dynamic_typing=True)
        value = node.declare_parameter(name, default, loose).value
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, list) and isinstance(value, (list, tuple)) and \
            all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    shown = "a list" if isinstance(default, list) else type(default).__name__
    raise ValueError(f"parameter {name!r} must be {shown}, got {value!r}")
