"""Parameters declared once: a frozen dataclass is the schema, the default and the validation.

A node's configuration is a frozen dataclass whose fields carry their unit and
description in ``field(metadata=param(...))``. :func:`declare_config` (in
:mod:`mrnav_sim.ros.ros_params`) turns the dataclass into ROS parameters with
those descriptions and builds the validated instance from the values the node
was given (``--ros-args -p`` or ``--params-file``); the core gets the plain
dataclass. Validation lives in the dataclass's ``__post_init__``, so a config
built in a test, a command or a node is checked by the same code.

This module has no ROS dependency.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping


def param(description: str, unit: str = "", choices: tuple[str, ...] = ()) -> dict[str, Any]:
    """Field metadata of one parameter: ``description``, SI ``unit`` (empty if none), allowed ``choices``."""
    return {"description": description, "unit": unit, "choices": tuple(choices)}


def describe(cls: type) -> list[tuple[str, Any, str, str]]:
    """Rows ``(name, default, unit, description)`` of a config dataclass, for docs and ``--help``."""
    rows = []
    for f in dataclasses.fields(cls):
        meta = f.metadata or {}
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        rows.append((f.name, default, meta.get("unit", ""), meta.get("description", "")))
    return rows


def check_choices(instance: Any) -> None:
    """Raise ValueError for any field whose value is not among its declared ``choices``, or for a field declared
    ``bool`` given anything but true or false (a word such as "false" or "maybe" would be taken for true)."""
    for f in dataclasses.fields(instance):
        if f.type in (bool, "bool") and not isinstance(getattr(instance, f.name), bool):
            raise ValueError(f"parameter {f.name!r} must be true or false, got {getattr(instance, f.name)!r}")
        choices = (f.metadata or {}).get("choices", ())
        if choices and getattr(instance, f.name) not in choices:
            raise ValueError(f"parameter {f.name!r} must be one of {', '.join(choices)}, "
                             f"got {getattr(instance, f.name)!r}")


def from_mapping(cls: type, values: Mapping[str, Any]) -> Any:
    """Build ``cls`` from a mapping, refusing unknown keys with a clear message."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown parameter(s) for {cls.__name__}: {', '.join(unknown)} "
                         f"(known: {', '.join(sorted(names))})")
    return cls(**dict(values))
