"""Write a rosbag2 in MCAP storage from raw CDR messages (pure: the ``rosbags`` library, no rclpy).

The bag is a folder with ``metadata.yaml`` and ``<folder name>.mcap``, as ``ros2 bag record -s mcap``
writes it (rosbag2 format version 9, Jazzy). Each topic's MCAP schema is the full ``ros2msg``
definition of its type, with every nested type, so the bag decodes without the packages that
define the types. Messages are stored as they came off the wire (CDR bytes); nothing is
deserialised. ``custom_data`` (strings) lands in ``metadata.yaml`` and in the MCAP metadata
record ``rosbag2``: mrnav keeps there what a report needs beyond the messages (see
:mod:`mrnav_sim.record.bag_run`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.writer import CompressionMode

from mrnav_sim.record import mcap_chunks
from mrnav_sim.record.bag_types import ensure_type, make_typestore

STORAGE = "mcap"
"""rosbag2 storage identifier of the bags mrnav writes."""
ROS_DISTRO = "jazzy"
"""``ros_distro`` of the bag's ``metadata.yaml``: the distro of the graph and message definitions recorded."""


@dataclass(frozen=True)
class OfferedQos:
    """The QoS a publisher offers, as far as a bag keeps it (``ros2 bag play`` replays with it).

    Attributes
    ----------
    reliable : bool
        RELIABLE (True) or BEST_EFFORT.
    transient_local : bool
        TRANSIENT_LOCAL (latched, True) or VOLATILE.
    depth : int
        History depth (KEEP_LAST), >= 1.
    """

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10

    def to_rosbags(self) -> Qos:
        zero = QosTime(sec=0, nsec=0)
        return Qos(history=QosHistory.KEEP_LAST, depth=int(self.depth),
                   reliability=QosReliability.RELIABLE if self.reliable else QosReliability.BEST_EFFORT,
                   durability=QosDurability.TRANSIENT_LOCAL if self.transient_local else QosDurability.VOLATILE,
                   deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
                   liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)


class BagWriter:
    """An open rosbag2 (MCAP) being written; topics can be added at any time before :meth:`close`.

    Parameters
    ----------
    path : Path
        The bag folder to create; it must not exist yet (``rosbags`` never overwrites).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._store = make_typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        # The storage plugin takes the messages itself (see write) where the writer is as rosbags 0.11 makes it.
        self._direct = (getattr(self._writer, "compression_mode", None) == CompressionMode.NONE
                        and getattr(self._writer, "storage", None) is not None
                        and isinstance(getattr(self._writer, "counts", None), dict)
                        and isinstance(getattr(self._writer, "min_timestamp", None), int)
                        and isinstance(getattr(self._writer, "max_timestamp", None), int))
        # write_many hands a batch's records to the storage at once, and its chunks' indexes are written with numpy,
        # where the storage is rosbags 0.11's uncompressed McapWriter (mrnav_sim.record.mcap_chunks)
        self._bulk = self._direct and mcap_chunks.usable(self._writer.storage)
        if self._bulk:
            storage = self._writer.storage
            storage.close_chunk = lambda: mcap_chunks.close_chunk(storage)  # also when rosbags closes one
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    @property
    def typestore(self):
        """The ``rosbags`` type store holding every type of the bag's topics."""
        return self._store

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def add_topic(self, topic: str, msgtype: str, qos: Optional[list[OfferedQos]] = None) -> None:
        """Declare ``topic`` of type ``pkg/msg/Name`` with its publishers' QoS.

        Raises
        ------
        mrnav_sim.record.bag_types.UnknownMessageType
            When the type has no definition to store.
        """
        if topic in self._connections:
            return
        ensure_type(self._store, msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._store, offered_qos_profiles=[q.to_rosbags() for q in (qos or [])])
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Append one raw CDR message of ``topic`` (declared with :meth:`add_topic`), received at ``stamp_ns``.

        ``rosbags``' ``Writer.write`` first checks that the connection is one of the bag's with ``in`` on a list of
        dataclasses (each comparison builds two tuples of every field): with the 1000 topics of a 100-robot graph
        that check, not the writing, was most of the recorder's time (about 40 us a message). The connection here is
        always one this writer added, so without per-message compression (mrnav never compresses) the message goes
        straight to the storage plugin, as ``Writer.write`` itself then does (rosbags 0.11, ``requirements.lock``),
        and the writer's first and last receive times (the bag's ``starting_time`` and ``duration``) are kept as
        ``Writer.write`` keeps them.
        """
        conn, stamp_ns = self._connections[topic], int(stamp_ns)
        if self._direct:
            w = self._writer
            w.storage.write(conn, stamp_ns, data)
            w.counts[conn.id] += 1
            # what Writer.write also keeps: the bag's starting time and duration in metadata.yaml come from these
            if stamp_ns < w.min_timestamp:
                w.min_timestamp = stamp_ns
            if stamp_ns > w.max_timestamp:
                w.max_timestamp = stamp_ns
        else:
            self._writer.write(conn, stamp_ns, data)
        self.counts[topic] += 1

    def write_many(self, topics: Sequence[str], stamp_ns: int, datas: Sequence[bytes]) -> None:
        """Append one raw CDR message per topic of ``topics`` (``datas[i]`` on ``topics[i]``), all received at
        ``stamp_ns``: the rows of one batch (:mod:`mrnav_sim.record.bag_recorder`).

        The same records, message index entries, counts and times as :meth:`write` once per message (the bag reads
        back the same; ``tests/test_bag_file.py`` compares the files), but the records go into the open chunk as
        one ``write`` (:mod:`mrnav_sim.record.mcap_chunks`).
        """
        if not self._bulk:
            for topic, data in zip(topics, datas):
                self.write(topic, stamp_ns, data)
            return
        if not topics:
            return
        ts, w, counts = int(stamp_ns), self._writer, self.counts
        channels = [self._connections[topic].id for topic in topics]
        mcap_chunks.append(w.storage, channels, ts, datas)
        for cid in channels:
            w.counts[cid] += 1
        for topic in topics:
            counts[topic] += 1
        w.min_timestamp = min(ts, w.min_timestamp)
        w.max_timestamp = max(ts, w.max_timestamp)

    def flush(self) -> None:
        """Put what was written so far into the file: the open chunk, if it holds a message, closed as a complete
        chunk, and the file flushed. A launcher killed later (SIGKILL, the OOM killer) leaves these records for
        ``python -m mrnav_sim.report --recover``; without it the first chunk (1 MB, up to 15 s of a realtime run)
        stayed in memory and a kill left an empty file."""
        storage = getattr(self._writer, "storage", None)
        if self.closed or storage is None or not hasattr(storage, "bio"):
            return
        chunk = getattr(storage, "chunk", None)
        if chunk is not None and getattr(chunk, "msgs", None):
            storage.close_chunk()
        storage.bio.flush()

    def set_custom_data(self, key: str, value: str) -> None:
        """A string kept in ``metadata.yaml`` (``custom_data``); call before :meth:`close`."""
        self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes) and write ``metadata.yaml``. Idempotent."""
        if not self.closed:
            self.closed = True
            self._writer.close()
            # the distro whose message definitions the bag holds, as rosbag2 on Jazzy writes it (rosbags: 'rosbags')
            meta = self.path / "metadata.yaml"
            text = meta.read_text()
            if "ros_distro: rosbags\n" in text:
                meta.write_text(text.replace("ros_distro: rosbags\n", f"ros_distro: {ROS_DISTRO}\n", 1))
