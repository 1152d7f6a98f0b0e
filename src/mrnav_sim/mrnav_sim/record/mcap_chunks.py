"""Many messages at once into ``rosbags``' MCAP storage writer (pure: numpy and ``rosbags``, no rclpy).

``rosbags``' ``McapWriter.write`` (0.11, pinned in ``requirements.lock``) builds four small buffers per message,
and its ``close_chunk`` writes each message's index entry (receive time, offset) with two calls of its own: with
100 robots, 400 rows a step, about 3.5 us and 1.3 us a message in the launcher's recorder thread, whose CPU the
lockstep graph shares. Here a batch's records go into the open chunk as one write (:func:`append`) and a chunk's
message indexes are written from numpy arrays (:func:`close_chunk`): the same bytes in the same order, as
``tests/test_bag_file.py`` checks against the file ``rosbags`` writes message by message. The chunk is closed
once it holds more than :data:`CHUNK_BYTES`, checked after each batch (``rosbags``: after each message).

:func:`usable` tells whether a storage object is the writer these functions know; otherwise
:class:`mrnav_sim.record.bag_file.BagWriter` writes message by message through ``rosbags``.
"""
from __future__ import annotations

import struct
from collections import defaultdict
from io import BytesIO
from typing import Sequence

import numpy as np
from rosbags.rosbag2.storage_mcap import PendingChunk, write_record, write_string, write_uint32, write_uint64

CHUNK_BYTES = 2 ** 20
"""Chunk size [bytes] after which ``rosbags`` closes a chunk."""
MESSAGE = struct.Struct("<BQHIQQ")
"""An MCAP Message record's head: opcode 0x05, record length, channel id, sequence (0), log and publish time [ns]."""
MESSAGE_HEAD = MESSAGE.size - 9  # the record length counts the bytes after opcode and length field
INDEX = struct.Struct("<BQHI")
"""An MCAP Message Index record's head: opcode 0x07, record length, channel id, length of its entries [bytes]."""
INDEX_HEAD = INDEX.size - 9
NO_TIME = 2 ** 63 - 1
"""A new chunk's start time, as ``rosbags`` sets it."""


def usable(storage) -> bool:
    """True when ``storage`` is ``rosbags``' uncompressed ``McapWriter`` with the attributes used here."""
    chunk = getattr(storage, "chunk", None)
    return (type(storage).__name__ == "McapWriter" and type(storage).__module__ == "rosbags.rosbag2.storage_mcap"
            and getattr(storage, "compression", None) == ""
            and isinstance(getattr(storage, "channel_stats", None), dict)
            and isinstance(getattr(storage, "chunks", None), list)
            and all(isinstance(getattr(storage, a, None), int) for a in ("message_start_time", "message_end_time"))
            and all(hasattr(chunk, a) for a in ("bio", "msgs", "message_start_time", "message_end_time")))


def append(storage, channels: Sequence[int], stamp_ns: int, datas: Sequence[bytes]) -> None:
    """Append one Message record per channel id of ``channels`` (``datas[i]`` on ``channels[i]``), all logged and
    published at ``stamp_ns``, to ``storage``'s open chunk, with their index entries, channel counts and times; close
    the chunk when it is full."""
    if not channels:
        return
    ts = int(stamp_ns)
    chunk = storage.chunk
    bio, index, stats = chunk.bio, chunk.msgs, storage.channel_stats
    offset = bio.tell()
    parts = []
    pack = MESSAGE.pack
    for cid, data in zip(channels, datas):
        index[cid].append((ts, offset))
        size = len(data)
        parts.append(pack(0x05, MESSAGE_HEAD + size, cid, 0, ts, ts))
        parts.append(data)
        offset += MESSAGE.size + size
        stats[cid] += 1
    bio.write(b"".join(parts))
    storage.message_start_time = min(ts, storage.message_start_time)
    storage.message_end_time = max(ts, storage.message_end_time)
    chunk.message_start_time = min(ts, chunk.message_start_time)
    chunk.message_end_time = max(ts, chunk.message_end_time)
    if bio.tell() > CHUNK_BYTES:
        close_chunk(storage)


def close_chunk(storage) -> None:
    """``rosbags``' ``McapWriter.close_chunk`` (0.11.9), the same bytes, with the message indexes from numpy."""
    chunk, out = storage.chunk, storage.bio
    rec = BytesIO()
    write_uint64(rec, chunk.message_start_time)
    write_uint64(rec, chunk.message_end_time)
    write_uint64(rec, chunk.bio.tell())
    write_uint32(rec, 0)
    compressed = storage.compressor(chunk.bio.getvalue())
    write_string(rec, storage.compression)
    write_uint64(rec, len(compressed))
    rec.write(compressed)
    chunk_start = out.tell()
    write_record(out, 0x06, rec)
    chunk_end = out.tell()
    offsets: list[tuple[int, int]] = []
    for cid, msgs in chunk.msgs.items():
        offsets.append((cid, out.tell()))
        entries = np.asarray(msgs, dtype="<u8").tobytes()  # (receive time [ns], offset) per message
        out.write(INDEX.pack(0x07, INDEX_HEAD + len(entries), cid, len(entries)) + entries)
    rec = BytesIO()
    write_uint64(rec, chunk.message_start_time)
    write_uint64(rec, chunk.message_end_time)
    write_uint64(rec, chunk_start)
    write_uint64(rec, chunk_end - chunk_start)
    write_uint32(rec, len(offsets) * 10)
    for cid, offset in offsets:
        rec.write(struct.pack("<HQ", cid, offset))
    write_uint64(rec, out.tell() - chunk_end)
    write_string(rec, storage.compression)
    write_uint64(rec, len(compressed))
    write_uint64(rec, chunk.bio.tell())
    storage.chunks.append(rec)
    storage.chunk = PendingChunk(NO_TIME, 0, BytesIO(), defaultdict(list))
