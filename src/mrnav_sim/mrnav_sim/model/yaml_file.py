"""The one YAML reader of the files a user writes (scenarios, map YAMLs, disturbance profiles, task lists, training
and planner configs): PyYAML's safe loader, stricter where a silent reading would be a wrong one.

* A key given twice in one mapping is refused, naming the key, where it is and both lines (PyYAML keeps the last
  value without a word).
* Numbers are read the YAML 1.2 way (the core schema, as ROS 2's yaml-cpp and most tools read them):
  ``1e-6``, ``5e0`` and ``1.0e9`` are floats (YAML 1.1 wants a dot and a signed exponent: PyYAML read them as
  text); ``010`` is ten, not octal eight (octal is ``0o10``); ``5:00`` is text, not the base-60 number 300.
  Booleans stay as YAML 1.1 has them (``yes``, ``on`` ...).
* Nesting deeper than :data:`MAX_DEPTH` levels is refused ("nested too deeply") instead of a RecursionError.

Every problem is a :class:`yaml.YAMLError` (a :class:`yaml.MarkedYAMLError`), so a caller's ``except
yaml.YAMLError`` turns it into its own one-line message as before. Files the program writes itself (a run folder's
``scenario.yaml``, a bag's metadata) may still be read with ``yaml.safe_load``.

Pure Python, no ROS.
"""
from __future__ import annotations

import math
import re
from typing import Any, Optional

import yaml
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

MAX_DEPTH = 100
"""Deepest nesting of mappings and sequences read (a scenario is 4 deep; a ROS parameters file 5 or 6)."""

INT_TAG = "tag:yaml.org,2002:int"
FLOAT_TAG = "tag:yaml.org,2002:float"
INT_RE = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
"""A YAML 1.2 core-schema integer: decimal (leading zeros are decimal too), ``0o`` octal, ``0x`` hexadecimal."""
FLOAT_RE = re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
                      r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")
"""A YAML 1.2 core-schema float (an integer matches :data:`INT_RE` first)."""


class YamlFileError(yaml.MarkedYAMLError):
    """A YAML text this reader refuses though PyYAML would take it (a key given twice, nesting too deep).

    ``problem`` is the whole message (it names the place); ``problem_mark`` the place of the second key, or of the
    too-deep node."""


class StrictLoader(yaml.SafeLoader):
    """:class:`yaml.SafeLoader` with YAML 1.2 numbers and a nesting limit (see the module docstring); the duplicate
    keys are checked by :func:`load_yaml`, which knows each mapping's place in the document."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlFileError(None, None, f"nested too deeply (more than {MAX_DEPTH} levels of mappings and "
                                                f"lists)", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_yaml_int(self, node: ScalarNode) -> int:
        text = str(self.construct_scalar(node))
        value = text.strip()
        try:
            if value.startswith("0o"):
                return int(value[2:], 8)
            if value.startswith("0x"):
                return int(value[2:], 16)
            return int(value, 10)  # "010" is ten (YAML 1.2), not octal eight
        except ValueError:
            raise ConstructorError(None, None, f"not an integer: {text!r}", node.start_mark) from None


# the YAML 1.1 int and float resolvers replaced by the 1.2 core schema's (the others, bool, null, timestamp, kept)
StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag not in (INT_TAG, FLOAT_TAG)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
StrictLoader.add_implicit_resolver(INT_TAG, INT_RE, list("-+0123456789"))
StrictLoader.add_implicit_resolver(FLOAT_TAG, FLOAT_RE, list("-+0123456789."))
StrictLoader.add_constructor(INT_TAG, StrictLoader.construct_yaml_int)


if getattr(yaml, "__with_libyaml__", False):
    class FastLoader(yaml.CSafeLoader):
        """:class:`StrictLoader`'s reading with libyaml's C parser: the same resolvers and constructors, so the same
        documents, about five times faster (a task list of 10 000 tasks: 7.1 -> 1.5 s). It composes without the
        nesting limit (libyaml has its own, 1000 levels), which the duplicate-key walk then applies. A text it
        refuses is read again by :class:`StrictLoader`: every message is PyYAML's, with the line and its marker."""

    FastLoader.yaml_implicit_resolvers = StrictLoader.yaml_implicit_resolvers
    FastLoader.yaml_constructors = dict(StrictLoader.yaml_constructors)
else:  # a PyYAML built without libyaml: StrictLoader alone
    FastLoader = None


class StrictDumper(yaml.SafeDumper):
    """:class:`yaml.SafeDumper` that also quotes text a YAML 1.2 reader would take for a number (``'1e5'``,
    ``'010'``): what it writes, :func:`load_yaml` reads back the same (and so does ``yaml.safe_load``)."""


StrictDumper.add_implicit_resolver(INT_TAG, INT_RE, list("-+0123456789"))
StrictDumper.add_implicit_resolver(FLOAT_TAG, FLOAT_RE, list("-+0123456789."))


def dump_yaml(doc: Any, **options: Any) -> str:
    """``doc`` as YAML text (``yaml.safe_dump``'s ``options``), read back the same by :func:`load_yaml`."""
    return yaml.dump(doc, Dumper=StrictDumper, **options)


def load_yaml(text: str) -> Any:
    """The document of the YAML ``text`` (None for an empty one), read by :class:`StrictLoader`.

    Raises
    ------
    yaml.YAMLError
        PyYAML's own (syntax), or :class:`YamlFileError` for a key given twice or nesting too deep.
    """
    if FastLoader is not None:
        try:
            return _read(FastLoader(text))
        except YamlFileError as exc:
            if exc.problem_mark is None:  # a key given twice: our own words, the same from either parser (a file
                raise                     # of 10 000 tasks was otherwise read a second time, four times slower)
        except (yaml.YAMLError, RecursionError):
            pass  # libyaml's words (or a nesting too deep): read again by PyYAML's parser for its message
    return _read(StrictLoader(text))


def _read(loader: Any) -> Any:
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _refuse_duplicate_keys(loader, node)
        return loader.construct_document(node)
    except RecursionError:  # (the depth limit comes first; this is the last guard)
        raise YamlFileError(None, None, f"nested too deeply (more than {MAX_DEPTH} levels of mappings and lists)",
                            None) from None
    finally:
        loader.dispose()


def _refuse_duplicate_keys(loader: StrictLoader, root: Any) -> None:
    """Raise :class:`YamlFileError` for the first mapping (in document order) that has a key twice. Each node is
    visited once (aliases share theirs: an anchor repeated a million times costs nothing)."""
    seen_nodes: set = set()
    stack = [(root, "", 1)]
    while stack:
        node, where, depth = stack.pop()
        if id(node) in seen_nodes:
            continue
        seen_nodes.add(id(node))
        if depth > MAX_DEPTH and isinstance(node, (MappingNode, SequenceNode)):  # (FastLoader composes any depth)
            raise YamlFileError(None, None, f"nested too deeply (more than {MAX_DEPTH} levels of mappings and "
                                            f"lists)", node.start_mark)
        children = []
        if isinstance(node, MappingNode):
            first: dict = {}
            for key_node, value_node in node.value:
                if isinstance(key_node, ScalarNode) and key_node.tag == "tag:yaml.org,2002:merge":
                    children.append((value_node, where, depth + 1))
                    continue
                key = _key_of(loader, key_node)
                if key is not None:
                    if key in first:
                        raise YamlFileError(None, None, f"{where + ': ' if where else ''}key {key[1]!r} given twice "
                                                        f"({_lines(first[key].start_mark, key_node.start_mark)})",
                                            None)
                    first[key] = key_node
                    label = f"{where}.{key[1]}" if where else str(key[1])
                else:
                    label = where or "(a key)"
                children.append((value_node, label, depth + 1))
        elif isinstance(node, SequenceNode):
            children = [(item, f"{where}[{i}]", depth + 1) for i, item in enumerate(node.value)]
        stack.extend(reversed(children))


def _key_of(loader: StrictLoader, key_node: Any) -> Optional[tuple]:
    """A scalar key as ``(its kind, its value)`` (``1`` and ``1.0`` are one Python key, ``'1'`` another); None for
    a key that is a mapping or a list, or that cannot be read (the construction says why)."""
    if not isinstance(key_node, ScalarNode):
        return None
    try:
        value = loader.construct_object(key_node)
        hash(value)
    except (yaml.YAMLError, TypeError, ValueError):
        return None
    return (isinstance(value, str), value)


def _lines(a: Any, b: Any) -> str:
    if a.line == b.line:
        return f"line {a.line + 1}, columns {a.column + 1} and {b.column + 1}"
    return f"lines {a.line + 1} and {b.line + 1}"


def text_number_hint(value: Any) -> Optional[str]:
    """For a text ``value`` that Python reads as a finite number (``'1e-6'`` quoted, ``'1_000'``), the words to put in
    a type message: ``'1e-6' is read as text, not a number: write it as 1.0e-6, unquoted``; None otherwise (not
    text, or not a finite number). The form suggested is a number to YAML 1.1 readers too (a dot, a signed
    exponent)."""
    if not isinstance(value, str):
        return None
    plain = value.strip().replace("_", "")
    try:
        number = float(plain)
    except ValueError:
        return None
    if not math.isfinite(number):
        return None
    if re.fullmatch(r"[-+]?[0-9]+", plain):
        written = str(int(plain))
    else:  # the user's own digits where they are a number's (a dot and a signed exponent added), else Python's
        mantissa, _, exponent = (plain.lower() if FLOAT_RE.match(plain) else repr(number)).partition("e")
        written = mantissa if "." in mantissa else mantissa + ".0"
        if exponent:
            sign = "-" if exponent.startswith("-") else "+"
            written += f"e{sign}{exponent.lstrip('+-').lstrip('0') or '0'}"
    return f"{value!r} is read as text, not a number: write it as {written}, unquoted"


def number_message(value: Any, what: str = "a finite number") -> str:
    """The type message of a ``value`` that should be a number: ``must be a finite number, got X``, or what
    :func:`text_number_hint` says about a number written as text."""
    return text_number_hint(value) or f"must be {what}, got {value!r}"
