"""Message definitions for rosbag2 files: the ROS 2 Jazzy standard types plus the graph's own (pure, no rclpy).

A bag carries the full text definition of every message type it holds (MCAP schemas in
``ros2msg`` encoding), so that readers without ``mrnav_msgs`` (Foxglove, PlotJuggler,
``rosbags``) decode it. The standard types come from the ``rosbags`` type store of Jazzy;
any other type (``mrnav_msgs/msg/...``, or what a later node publishes) is parsed from its
``.msg`` file in an ament prefix: ``$AMENT_PREFIX_PATH`` entries and this interpreter's prefix
(where ``make setup`` installs ``mrnav_msgs``), ``<prefix>/share/<pkg>/msg/<Name>.msg``.

Actions publish two topics: ``<action>/_action/status`` (``action_msgs/msg/GoalStatusArray``, a
standard type) and ``<action>/_action/feedback``, whose type ``<pkg>/action/<Name>_FeedbackMessage``
has no file of its own: rosidl implies it from ``share/<pkg>/action/<Name>.action`` as
``unique_identifier_msgs/UUID goal_id`` followed by the action's feedback part. It is registered so,
the feedback part under the message name ``<pkg>/msg/<Name>_Feedback`` (the ``rosbags`` definition
writer names nested types ``pkg/msg/Name`` only; the bytes on the wire are the same).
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


FEEDBACK_MESSAGE = "_FeedbackMessage"
"""Suffix of an action's implied feedback message type (``pkg/action/Name_FeedbackMessage``)."""


def _action_part(pkg: str, action: str, index: int, prefixes: Iterable[Path]) -> Optional[str]:
    """Part ``index`` (0 goal, 1 result, 2 feedback) of ``share/<pkg>/action/<action>.action``, or None."""
    for prefix in prefixes:
        path = Path(prefix) / "share" / pkg / "action" / f"{action}.action"
        if path.is_file():
            parts, current = [], []
            for line in path.read_text().splitlines():
                if line.strip() == "---":
                    parts.append("\n".join(current))
                    current = []
                else:
                    current.append(line)
            parts.append("\n".join(current))
            return parts[index] + "\n" if len(parts) == 3 else None
    return None


def definition_text(msgtype: str, prefixes: Iterable[Path]) -> Optional[str]:
    """The ``.msg`` text of ``msgtype``: its ``.msg`` file, or for an action's feedback message (and its feedback
    part, ``pkg/msg/<Name>_Feedback``) the text rosidl implies from the ``.action`` file; None when there is none."""
    prefixes = list(prefixes)
    path = find_msg_file(msgtype, prefixes)
    if path is not None:
        return path.read_text()
    pkg, kind, name = msgtype.split("/")
    if kind == "action" and name.endswith(FEEDBACK_MESSAGE):
        action = name[: -len(FEEDBACK_MESSAGE)]
        if _action_part(pkg, action, 2, prefixes) is None:
            return None
        return f"unique_identifier_msgs/msg/UUID goal_id\n{pkg}/msg/{action}_Feedback feedback\n"
    if kind == "msg" and name.endswith("_Feedback"):
        return _action_part(pkg, name[: -len("_Feedback")], 2, prefixes)
    return None


def make_typestore() -> Typestore:
    """A fresh type store holding the ROS 2 Jazzy standard message types."""
    return get_typestore(Stores.ROS2_JAZZY)


def ensure_type(store: Typestore, msgtype: str, prefixes: Optional[Iterable[Path]] = None) -> None:
    """Register ``msgtype`` (``pkg/msg/Name``, or an action's ``pkg/action/Name_FeedbackMessage``) and, recursively,
    the types it uses, unless ``store`` has them.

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
        text = definition_text(name, prefixes)
        if text is None:
            raise UnknownMessageType(f"no definition for message type '{name}' (searched "
                                     f"{', '.join(str(p) for p in prefixes)} for share/.../{name}.msg)")
        types = get_types_from_msg(text, name)
        missing = [dep for fields in types.values() for dep in _referenced(fields) if dep not in store.fielddefs]
        if missing:
            pending += [name, *missing]
            if any(dep not in store.fielddefs and definition_text(dep, prefixes) is None for dep in missing):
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
