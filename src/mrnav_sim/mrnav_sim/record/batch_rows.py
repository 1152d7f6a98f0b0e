"""One row of a step-bridge batch as the CDR bytes of the per-robot message it stands for (ROS adapter).

A bag recorder that takes ``/<robot>/odom`` (and the other batched lanes, see
:mod:`mrnav_sim.ros.step_bridge`) from one batch per step must still store each robot's message as the
publisher's serialisation of ``nav_msgs/Odometry`` (or ``WheelVelocities``, ``TrackingError``). Filling the
message with the codec and calling rclpy's ``serialize_message`` costs about 20 us per Odometry; a recorder
of 100 robots stores about 400 such rows per step. So :class:`RowSerializer` serialises each robot's message
once as a template, finds where in the bytes each numeric column of the batch lands (by serialising it
once more with that column set to a marker value, through the codec's own ``fill``), and then writes
every row's values into a copy of the template. The string columns (a command's ``frame_id``) and the robot
name select the template. Whatever the layout search cannot place exactly (not little-endian CDR, a value
that moved other bytes, a layout that does not decode back to the codec's message) is serialised by rclpy
instead. Alignment padding is zero in the templates (as ``rosbags`` serialises; rclpy leaves whatever was in
memory there, so its own bytes for one message vary in those places); every decoder skips it
(``tests/test_bag_batches.py`` compares the rows' bytes with rclpy's and with ``rosbags``').

*A batch at once.* The rows of a batch are written together with numpy (:meth:`RowSerializer.rows`): the rows
whose templates share one layout (length and column offsets: all robots whose names are as long) are one
``(rows, bytes)`` array, copied from the stacked templates, each run of adjacent columns assigned for all rows
at once through a packed structured dtype; then each row's bytes are cut out. For a given order of robots (and
string columns) the grouping is made once and kept (:class:`_Plan`). About 1 us a row against 8 to 10 us a row
written one by one with ``struct.pack_into`` (:meth:`RowSerializer.row_by_row`, kept as the reference the
tests compare with).
"""
from __future__ import annotations

import struct
from typing import Any, Container, Optional

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

NUMERIC = {"sequence<double>": ("d", 1.2345678901234567e+300), "sequence<int32>": ("i", 0x5A5B5C5D),
           "sequence<uint32>": ("I", 0x6A6B6C6D)}
"""Batch column type -> (struct code, marker value with no zero byte) of the columns written into templates."""
CDR_LE = b"\x00\x01"
"""Encapsulation id of little-endian plain CDR, the first two bytes of every message Fast DDS sends here."""


PLANS_KEPT = 64
"""Row orders (robot names and string columns of a batch) whose grouping a serializer keeps; more start anew."""


class _Template:
    """The serialised message of one robot (and string columns) with the byte offsets of the numeric columns."""

    __slots__ = ("data", "runs", "layout")

    def __init__(self, data: bytes, runs: Optional[list]) -> None:
        self.data = data
        self.runs = runs  # [(byte offset, Struct, column indices)] per run of adjacent columns; None: rclpy
        # what rows packed together must share: their length and every run's offset, format and columns
        self.layout = None if runs is None else (len(data), tuple((o, p.format, tuple(c)) for o, p, c in runs))


class _Group:
    """Rows of one batch order that share a template layout: their indices, stacked templates and runs."""

    __slots__ = ("rows", "index", "base", "runs")

    def __init__(self, rows: list[int], templates: list[_Template]) -> None:
        self.rows = rows                                   # row indices in the batch
        self.index = np.asarray(rows, dtype=np.intp)
        self.base = np.stack([np.frombuffer(t.data, dtype=np.uint8) for t in templates])  # (rows, bytes)
        # per run: (byte offset, packed structured dtype of its columns, column indices)
        self.runs = [(offset, np.dtype([(f"c{k}", "<" + code) for k, code in enumerate(pack.format.lstrip("<"))]),
                      columns) for offset, pack, columns in templates[0].runs]


class _Plan:
    """How the rows of a batch with one order of robots (and string columns) are written: groups, and the rows
    serialised by rclpy."""

    __slots__ = ("groups", "single")

    def __init__(self, groups: list[_Group], single: list[int]) -> None:
        self.groups = groups
        self.single = single  # row indices whose template has no layout (rclpy serialises them)


class RowSerializer:
    """``rows(batch)`` / ``row(batch, j)``: the rows of a batch of ``codec`` as CDR bytes.

    Parameters
    ----------
    codec : class
        ``OdometryCodec``, ``WheelVelocitiesCodec`` or ``TrackingErrorCodec`` (``batch_type``, ``new_message``,
        ``fill``, ``row_strings``).
    store : rosbags Typestore, optional
        The type store to zero the padding with (:meth:`mrnav_sim.record.bag_file.BagWriter.typestore`; made when
        first needed otherwise, about 0.1 s).
    """

    def __init__(self, codec, store=None) -> None:
        self.codec = codec
        fields = codec.batch_type.get_fields_and_field_types()
        self.numeric = [name for name, kind in fields.items() if kind in NUMERIC]
        self._codes = [NUMERIC[fields[name]] for name in self.numeric]
        self.strings = [name for name, kind in fields.items() if kind == "sequence<string>" and name != "robot_names"]
        self._templates: dict[tuple, _Template] = {}
        self._plans: dict[tuple, _Plan] = {}  # (robot names, string columns) of a batch -> how its rows are written
        self._msgs: dict[str, Any] = {}  # robot -> the message object refilled for the rclpy path
        self._store = store  # rosbags type store (to zero the padding; the bag writer's, or made when first needed)

    def prepare(self, robot: str) -> None:
        """Make ``robot``'s template ahead of its first batch (about 0.5 ms: a recorder calls it when it takes the
        robot's topic from batches, before simulated time runs), with the string columns a mrnav node sends
        (``codec.row_strings``); a row with other strings gets its own template when it first comes."""
        key = (robot, *self.codec.row_strings(robot))
        if len(key) == 1 + len(self.strings) and key not in self._templates:
            self._templates[key] = self._template(key)

    def row(self, batch, j: int) -> bytes:
        """The serialised per-robot message of row ``j`` of ``batch``."""
        return self.row_by_row(batch, only=j)[0][1]

    def rows(self, batch, robots: Optional[Container] = None) -> list[tuple[str, bytes]]:
        """``(robot, serialised message)`` of every row of ``batch`` in order (those of ``robots`` only, when
        given), all rows at once (*A batch at once* in the module docstring); the same bytes as
        :meth:`row_by_row`."""
        names = batch.robot_names
        strings = [tuple(getattr(batch, name)) for name in self.strings]
        key = (tuple(names), *strings)
        plan = self._plans.get(key)
        if plan is None:
            if len(self._plans) >= PLANS_KEPT:
                self._plans.clear()
            plan = self._plans[key] = self._plan(names, strings)
        out: list = [None] * len(names)
        if plan.groups:
            columns = [np.asarray(column) if len(column) else np.zeros(len(names))
                       for column in (getattr(batch, name) for name in self.numeric)]
            for group in plan.groups:
                buf = group.base.copy()
                index = group.index
                for offset, dtype, cols in group.runs:
                    packed = np.empty(len(index), dtype=dtype)
                    for field, c in zip(dtype.names, cols):
                        packed[field] = columns[c][index]
                    buf[:, offset:offset + dtype.itemsize] = packed.view(np.uint8).reshape(len(index), dtype.itemsize)
                for j, data in zip(group.rows, buf):
                    out[j] = data.tobytes()
        for j in plan.single:
            out[j] = self._serialize(batch, j, names[j])
        if robots is None:
            return list(zip(names, out))
        return [(robot, data) for robot, data in zip(names, out) if robot in robots]

    def _plan(self, names, strings: list[tuple]) -> _Plan:
        layouts: dict[tuple, tuple[list, list]] = {}  # layout -> (rows, templates)
        single = []
        for j, robot in enumerate(names):
            key = (robot, *(column[j] for column in strings))
            template = self._templates.get(key)
            if template is None:
                template = self._templates[key] = self._template(key)
            if template.layout is None:
                single.append(j)
                continue
            rows, templates = layouts.setdefault(template.layout, ([], []))
            rows.append(j)
            templates.append(template)
        return _Plan([_Group(rows, templates) for rows, templates in layouts.values()], single)

    def row_by_row(self, batch, robots: Optional[Container] = None,
                   only: Optional[int] = None) -> list[tuple[str, bytes]]:
        """What :meth:`rows` returns, made one row at a time with ``struct.pack_into`` (or row ``only``)."""
        names = batch.robot_names
        # an empty numeric column is all zeros (OdometryBatch's covariances of exact odometry)
        columns = [column if len(column) else [0.0] * len(names)
                   for column in (getattr(batch, name) for name in self.numeric)]
        strings = [getattr(batch, name) for name in self.strings]
        out = []
        for j in (range(len(names)) if only is None else (only,)):
            robot = names[j]
            if robots is not None and robot not in robots:
                continue
            key = (robot, *(column[j] for column in strings))
            template = self._templates.get(key)
            if template is None:
                template = self._templates[key] = self._template(key)
            if template.runs is None:
                out.append((robot, self._serialize(batch, j, robot)))
                continue
            out.append((robot, self._pack(template, [column[j] for column in columns])))
        return out

    def _serialize(self, batch, j: int, robot: str) -> bytes:
        msg = self._msgs.get(robot)
        if msg is None:
            msg = self._msgs[robot] = self.codec.new_message(robot)
        return serialize_message(self.codec.fill(msg, batch, j))

    def _one_row(self, key: tuple, values: list):
        batch = self.codec.batch_type()
        batch.robot_names = [key[0]]
        for name, value in zip(self.strings, key[1:]):
            setattr(batch, name, [value])
        for name, value in zip(self.numeric, values):
            setattr(batch, name, [value])
        return batch

    def _template(self, key: tuple) -> _Template:
        """Serialise ``key``'s message with zeros, then once per numeric column with its marker, to find the offsets;
        the layout found must decode back to the message the codec fills (else rclpy serialises each row)."""
        zeros = [0] * len(self.numeric)
        base = self._serialize(self._one_row(key, zeros), 0, key[0])
        if base[:2] != CDR_LE:
            return _Template(base, None)
        base = self._zero_padding(base)
        placed = []  # (offset, code, column)
        for i, (code, marker) in enumerate(self._codes):
            values = list(zeros)
            values[i] = marker
            data = self._serialize(self._one_row(key, values), 0, key[0])
            packed = struct.pack("<" + code, marker)
            offset = data.find(packed)
            if len(data) != len(base) or offset < 0 or data.find(packed, offset + 1) >= 0:
                return _Template(base, None)
            placed.append((offset, code, i))
        placed.sort()
        runs, end = [], -1  # [byte offset, format, columns] of each run of adjacent columns
        for offset, code, i in placed:
            if offset < end:
                return _Template(base, None)
            if offset == end:
                runs[-1][1] += code
                runs[-1][2].append(i)
            else:
                runs.append([offset, "<" + code, [i]])
            end = offset + struct.calcsize("<" + code)
        template = _Template(base, [(offset, struct.Struct(fmt), columns) for offset, fmt, columns in runs])
        # Check: every column at once, each with its own value, decodes to what the codec fills.
        values = [marker - k if code in "iI" else marker * (1 + k) for k, (code, marker) in enumerate(self._codes)]
        expected = self.codec.fill(self.codec.new_message(key[0]), self._one_row(key, values), 0)
        if deserialize_message(self._pack(template, values), self.codec.msg_type) != expected:
            return _Template(base, None)
        return template

    def _zero_padding(self, data: bytes) -> bytes:
        """``data`` (rclpy's serialisation) with its alignment padding zeroed, as ``rosbags`` serialises the same
        message (rclpy leaves whatever was in memory in the padding, so its bytes for one message vary from call
        to call); ``data`` itself when the two differ in length or value."""
        from mrnav_sim.record.bag_types import ensure_type, make_typestore

        msg_type = self.codec.msg_type
        name = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
        if self._store is None:
            self._store = make_typestore()
        try:
            ensure_type(self._store, name)
            canonical = bytes(self._store.serialize_cdr(self._store.deserialize_cdr(data, name), name))
        except Exception:  # noqa: BLE001 - a type rosbags cannot handle: rclpy's bytes as they are
            return data
        same = (len(canonical) == len(data)
                and deserialize_message(canonical, msg_type) == deserialize_message(data, msg_type)
                and all(a == b or a == 0 for a, b in zip(canonical, data)))  # differs only where it writes zeros
        return canonical if same else data

    @staticmethod
    def _pack(template: _Template, values: list) -> bytes:
        buf = bytearray(template.data)
        for offset, pack, columns in template.runs:
            pack.pack_into(buf, offset, *[values[i] for i in columns])
        return bytes(buf)
