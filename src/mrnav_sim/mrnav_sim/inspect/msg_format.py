"""Render any rosidl Python message as the YAML text ``ros2 topic echo`` prints.

``rosidl_runtime_py`` (where ``ros2 topic echo`` gets ``message_to_yaml``) is not on PyPI,
so this module rebuilds the same conversion from what every generated message class
carries: ``__slots__`` (field order of the ``.msg`` file, each name with a leading
underscore) and ``get_fields_and_field_types()``. It imports no rclpy and no message
package; it works on any object that looks like a generated message.

Conversion rules, as in ``rosidl_runtime_py.convert.message_to_ordereddict``:

- nested messages become mappings, in ``.msg`` field order;
- fixed arrays (``numpy.ndarray``), sequences (``array.array``) and lists become lists;
  numpy scalars become Python numbers;
- ``bytes`` values (``byte`` fields) become strings of the same code points;
- ``truncate_length`` cuts strings and sequences longer than it and appends ``'...'``;
- ``no_arr`` / ``no_str`` replace arrays / strings by a short description.

The text is then written by PyYAML in block style with unlimited line width, exactly as
``yaml.dump`` does it for ``ros2 topic echo``::

    header:
      stamp:
        sec: 12
        nanosec: 500000000
      frame_id: map
    left: 0.25
    right: 0.3
"""
from __future__ import annotations

import array
import sys
from typing import Any, Optional

import numpy as np
import yaml

__all__ = [
    "is_message",
    "message_fields",
    "message_to_dict",
    "message_to_yaml",
    "value_to_yaml",
    "get_field",
]


def is_message(obj: Any) -> bool:
    """True when ``obj`` is an instance of a generated rosidl message class."""
    return (
        not isinstance(obj, type)
        and hasattr(type(obj), "get_fields_and_field_types")
        and hasattr(obj, "__slots__")
    )


def message_fields(msg: Any) -> list[tuple[str, str]]:
    """``(field name, rosidl type string)`` pairs in ``.msg`` order.

    The order comes from ``__slots__`` (``get_fields_and_field_types()`` is a dict built in
    the same order, but ``__slots__`` is what ``rosidl_runtime_py`` relies on too).

    Parameters
    ----------
    msg : rosidl message instance or class

    Returns
    -------
    list of (str, str)
        e.g. ``[('header', 'std_msgs/Header'), ('left', 'double'), ...]``.
    """
    types = msg.get_fields_and_field_types()
    slots = msg.__slots__
    names = [s[1:] if s.startswith("_") else s for s in slots]
    # Generated classes may carry extra private slots (e.g. '_check_fields' in newer
    # rosidl_python); keep only the message fields, in slot order.
    return [(n, types[n]) for n in names if n in types]


def _abbreviate_array(value: Any, field_type: str) -> str:
    """``<sequence type: double, length: 3>`` style summary of an array field."""
    t = field_type
    if t.startswith("sequence<") and t.endswith(">"):
        inner = t[len("sequence<"):-1]
        if "," in inner:  # bounded: sequence<double, 5>
            base, bound = (s.strip() for s in inner.rsplit(",", 1))
            return f"<sequence type: {base}[{bound}], length: {len(value)}>"
        return f"<sequence type: {inner}, length: {len(value)}>"
    if t.endswith("]") and "[" in t:  # fixed array: double[36]
        base, size = t[:-1].rsplit("[", 1)
        return f"<array type: {base}[{size}]>"
    return "unknown"


def _convert(
    value: Any,
    field_type: Optional[str],
    truncate_length: Optional[int],
    no_arr: bool,
    no_str: bool,
) -> Any:
    if isinstance(value, bytes):
        text = "".join(chr(c) for c in value)
        if truncate_length is not None and len(value) > truncate_length:
            text = "".join(chr(c) for c in value[:truncate_length]) + "..."
        return text
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        if no_arr and field_type is not None:
            return _abbreviate_array(value, field_type)
        items = list(value)
        cut = truncate_length is not None and len(items) > truncate_length
        if cut:
            items = items[:truncate_length]
        out = [_convert(v, None, truncate_length, no_arr, no_str) for v in items]
        if cut:
            out.append("...")
        return out
    if isinstance(value, dict):
        return {k: _convert(v, None, truncate_length, no_arr, no_str) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (bool, int, float)) or value is None:
        return value
    if is_message(value):
        return message_to_dict(value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return str(value)


def message_to_dict(
    msg: Any,
    *,
    truncate_length: Optional[int] = None,
    no_arr: bool = False,
    no_str: bool = False,
) -> dict:
    """Convert a message to nested plain dicts and lists, in ``.msg`` field order.

    Parameters
    ----------
    msg : rosidl message instance
    truncate_length : int, optional
        Strings and sequences longer than this are cut to it, with ``'...'`` appended.
        None keeps everything (``ros2 topic echo --full-length``).
    no_arr, no_str : bool
        Replace array / string fields by a one-line description.

    Returns
    -------
    dict
        Field name -> value (dict for nested messages, list for arrays, Python scalars).

    Raises
    ------
    TypeError
        When ``msg`` is not a rosidl message.
    """
    if not is_message(msg):
        raise TypeError(f"not a ROS message: {type(msg).__name__}")
    out: dict = {}
    for name, field_type in message_fields(msg):
        out[name] = _convert(getattr(msg, name), field_type, truncate_length, no_arr, no_str)
    return out


class _Dumper(yaml.SafeDumper):
    """SafeDumper that never sorts keys (message field order is kept)."""


def _dump(data: Any, flow_style: bool) -> str:
    text = yaml.dump(
        data,
        Dumper=_Dumper,
        sort_keys=False,
        allow_unicode=True,
        width=sys.maxsize,
        default_flow_style=flow_style,
    )
    # A plain scalar document ends with an explicit '...' end marker; drop it.
    if text.endswith("\n...\n"):
        text = text[: -len("...\n")]
    return text


def message_to_yaml(
    msg: Any,
    *,
    truncate_length: Optional[int] = None,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    """YAML text of a message, as ``ros2 topic echo`` prints it (ends with a newline).

    Parameters
    ----------
    msg : rosidl message instance
    truncate_length, no_arr, no_str : see :func:`message_to_dict`
    flow_style : bool
        One-line ``{a: 1, b: [..]}`` style (``ros2 topic echo --flow-style``).

    Returns
    -------
    str
    """
    data = message_to_dict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return _dump(data, flow_style)


def value_to_yaml(
    value: Any,
    *,
    truncate_length: Optional[int] = None,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    """YAML text of a message or of a single field value (``ros2 topic echo --field``)."""
    if is_message(value):
        return message_to_yaml(
            value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str, flow_style=flow_style
        )
    data = _convert(value, None, truncate_length, no_arr, no_str)
    return _dump(data, flow_style)


def get_field(msg: Any, path: str) -> Any:
    """The value at a dotted field path, e.g. ``get_field(odom, 'pose.pose.position.x')``.

    Raises
    ------
    ValueError
        When a path component is not a field of the (sub)message it is applied to.
    """
    value = msg
    walked: list[str] = []
    for part in [p for p in path.split(".") if p]:
        names = [n for n, _ in message_fields(value)] if is_message(value) else []
        if part not in names:
            where = ".".join(walked) or "the message"
            raise ValueError(
                f"'{part}' is not a field of {where}"
                + (f" (fields: {', '.join(names)})" if names else " (not a message)")
            )
        value = getattr(value, part)
        walked.append(part)
    return value
