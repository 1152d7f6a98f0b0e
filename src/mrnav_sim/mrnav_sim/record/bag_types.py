"""Message definitions for rosbag2 files: the ROS 2 Jazzy standard types plus the graph's own (pure, no rclpy).

A bag carries the full text definition of every message type it holds (MCAP schemas in
``ros2msg`` encoding), so that readers without ``mrnav_msgs`` (Foxglove, PlotJuggler,
``rosbags``) decode it. The standard types come from the ``rosbags`` type store of Jazzy;
any other type (``mrnav_msgs/msg/...``, or what a later node publishes) is parsed from its
``.msg`` file in an ament prefix: ``$AMENT_PREFIX_PATH`` entries and this interpreter's prefix
(where ``make setup`` installs ``mrnav_msgs``), ``<prefix>/share/<pkg>/msg/<Name>.msg``.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Iterable, Optional

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore


class UnknownMessageType(LookupError):
    """A message type with neither a standard definition nor a ``.msg`` file in any ament prefix."""


def ament_prefixes() -> list[Path]:
    """Prefixes searched for ``share/<pkg>/msg/*.msg``: ``$AMENT_PREFIX_PATH`` first, then ``sys.prefix``."""
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    paths.append(Path(sys.prefix))
    return list(dict.fromkeys(paths))


def find_msg_file(msgtype: str, prefixes: Optional[Iterable[Path]] = None) -> Optional[Path]:
    """The ``.msg`` file of ``pkg/msg/Name`` in the first prefix that has it, or None."""
    pkg, kind, name = msgtype.split("/")
    for prefix in prefixes if prefixes is not None else ament_prefixes():
        path = Path(prefix) / "share" / pkg / kind / f"{name}.msg"
        if path.is_file():
            return path
    return None


def make_typestore() -> Typestore:
    """A fresh type store holding the ROS 2 Jazzy standard message types."""
    return get_typestore(Stores.ROS2_JAZZY)


def ensure_type(store: Typestore, msgtype: str, prefixes: Optional[Iterable[Path]] = None) -> None:
    """Register ``msgtype`` (``pkg/msg/Name``) and, recursively, the types it uses, unless ``store`` has them.

    Raises
    ------
    UnknownMessageType
        When a type has no definition anywhere.
    """
    prefixes = list(prefixes) if prefixes is not None else ament_prefixes()
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in store.fielddefs:
            continue
        path = find_msg_file(name, prefixes)
        if path is None:
            raise UnknownMessageType(f"no definition for message type '{name}' (searched "
                                     f"{', '.join(str(p) for p in prefixes)} for share/.../{name}.msg)")
        types = get_types_from_msg(path.read_text(), name)
        missing = [dep for fields in types.values() for dep in _referenced(fields) if dep not in store.fielddefs]
        if missing:
            pending += [name, *missing]
            if any(dep not in store.fielddefs and find_msg_file(dep, prefixes) is None for dep in missing):
                raise UnknownMessageType(f"message type '{name}' uses types with no definition: {missing}")
            continue
        store.register(types)


def _referenced(fields) -> list[str]:
    """Names of the message types a parsed ``(consts, fields)`` definition refers to."""
    out = []

    def walk(desc) -> None:
        kind, rest = desc
        if getattr(kind, "name", "") == "NAME":
            out.append(rest)
        elif isinstance(rest, tuple) and rest and isinstance(rest[0], tuple):
            walk(rest[0])

    for _fname, desc in fields[1]:
        walk(desc)
    return out
