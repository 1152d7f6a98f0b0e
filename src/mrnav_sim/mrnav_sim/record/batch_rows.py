"""One row of a step-bridge batch as the CDR bytes of the per-robot message it stands for (ROS adapter).

A bag recorder that takes ``/<robot>/odom`` (and the other batched lanes, see
:mod:`mrnav_sim.ros.step_bridge`) from one batch per step must still store each robot's message as the
publisher's serialisation of ``nav_msgs/Odometry`` (or ``WheelVelocities``, ``TrackingError``). Filling the
message with the codec and calling rclpy's ``serialize_message`` costs about 20 us per Odometry; a recorder
of 100 robots stores about 400 such rows per step. So :class:`RowSerializer` serialises each robot's message
once as a template, finds where in the bytes each numeric column of the batch lands (by serialising it
once more with that column set to a marker value, through the codec's own ``fill``), and then writes
every row's values into a copy of the template with ``struct.pack_into``, one call per run of adjacent
columns (about 4 us a row). The string
columns (a command's ``frame_id``) and the robot name select the template. Whatever the layout search cannot
place exactly (not little-endian CDR, a value that moved other bytes, a layout that does not decode back to
the codec's message) is serialised by rclpy instead. Alignment padding is zero in the templates (rclpy leaves
whatever was in memory there); every decoder skips it (``tests/test_bag_batches.py`` decodes the rows).
"""
from __future__ import annotations

import struct
from typing import Any, Container, Optional

from rclpy.serialization import deserialize_message, serialize_message

NUMERIC = {"sequence<double>": ("d", 1.2345678901234567e+300), "sequence<int32>": ("i", 0x5A5B5C5D),
           "sequence<uint32>": ("I", 0x6A6B6C6D)}
"""Batch column type -> (struct code, marker value with no zero byte) of the columns written into templates."""
CDR_LE = b"\x00\x01"
"""Encapsulation id of little-endian plain CDR, the first two bytes of every message Fast DDS sends here."""


class _Template:
    """The serialised message of one robot (and string columns) with the byte offsets of the numeric columns."""

    __slots__ = ("data", "runs")

    def __init__(self, data: bytes, runs: Optional[list]) -> None:
        self.data = data
        self.runs = runs  # [(byte offset, Struct, column indices)] per run of adjacent columns; None: rclpy


class RowSerializer:
    """``rows(batch)`` / ``row(batch, j)``: the rows of a batch of ``codec`` as CDR bytes.

    Parameters
    ----------
    codec : class
        ``OdometryCodec``, ``WheelVelocitiesCodec`` or ``TrackingErrorCodec`` (``batch_type``, ``new_message``,
        ``fill``).
    """

    def __init__(self, codec) -> None:
        self.codec = codec
        fields = codec.batch_type.get_fields_and_field_types()
        self.numeric = [name for name, kind in fields.items() if kind in NUMERIC]
        self._codes = [NUMERIC[fields[name]] for name in self.numeric]
        self.strings = [name for name, kind in fields.items() if kind == "sequence<string>" and name != "robot_names"]
        self._templates: dict[tuple, _Template] = {}
        self._msgs: dict[str, Any] = {}  # robot -> the message object refilled for the rclpy path

    def row(self, batch, j: int) -> bytes:
        """The serialised per-robot message of row ``j`` of ``batch``."""
        return self.rows(batch, only=j)[0][1]

    def rows(self, batch, robots: Optional[Container] = None, only: Optional[int] = None) -> list[tuple[str, bytes]]:
        """``(robot, serialised message)`` of every row of ``batch`` in order (those of ``robots`` only, when
        given; or row ``only``)."""
        columns = [getattr(batch, name) for name in self.numeric]
        strings = [getattr(batch, name) for name in self.strings]
        names = batch.robot_names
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

    @staticmethod
    def _pack(template: _Template, values: list) -> bytes:
        buf = bytearray(template.data)
        for offset, pack, columns in template.runs:
            pack.pack_into(buf, offset, *[values[i] for i in columns])
        return bytes(buf)
