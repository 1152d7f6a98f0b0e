"""A bag that was never closed (a launcher killed by SIGKILL, the OOM killer, a power cut), made whole again.

``bringup`` writes ``metadata.yaml`` and the MCAP summary when it closes the bag, after the mission; a launcher that
is killed leaves ``bag/bag.mcap`` with the records written so far (the MCAP chunks flushed before the kill: a chunk
goes to disk when it is full, 1 MB, and at least every 2 s, ``recorder_thread.FLUSH_PERIOD_S``) and no end. :func:`salvage_mcap` reads the complete records of such a file (pure: the MCAP format, no ROS), stopping at the
first record the kill cut off or whose chunk checksum fails. :func:`recover_run_bag` writes them into a new bag of
the usual form (:class:`mrnav_sim.record.bag_file.BagWriter`: indexed MCAP, ``metadata.yaml``) with the run data a
report needs (:mod:`mrnav_sim.record.bag_run`) taken from the run folder (``scenario.yaml``, ``plan.json``), keeps
the original folder as ``bag.unclosed/``, and puts the new one at ``bag/``. ``ros2 bag reindex`` does the first half
on a ROS installation; rosbag2 is not on PyPI.
"""
from __future__ import annotations

import json
import shutil
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END, OP_FOOTER = 0x01, 0x03, 0x04, 0x05, 0x06, 0x0F, 0x02
UNCLOSED = "bag.unclosed"
"""Where :func:`recover_run_bag` keeps the folder of the bag it recovered from (next to ``bag/``)."""
KILLED = "the launcher was killed before the end of the run; its bag was recovered (python -m mrnav_sim.report --recover)"
"""``metrics.json``'s ``failures["mission"]`` of a recovered run (``failures`` maps a part or robot to a message, as the
launcher writes it; each robot not at its goal gets its own entry, see :func:`mrnav_sim.record.bag_run.run_metrics`)."""


class RecoverError(Exception):
    """A bag that cannot be recovered (message for the user)."""


@dataclass
class Salvage:
    """The complete records of an MCAP file that was never closed.

    Attributes
    ----------
    schemas : id -> (name, encoding, data) of each schema record (``pkg/msg/Name``, ``ros2msg``, definition)
    channels : id -> (schema id, topic, message encoding, metadata) of each channel record
    messages : (channel id, log time [ns], data) of each message record, in file order
    used_bytes, total_bytes : the file's bytes read as complete records, and its size
    stop : why the scan ended before the file's end ("" when it read to the end)
    """

    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    used_bytes: int = 0
    total_bytes: int = 0
    stop: str = ""


def _string(buf: memoryview, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, at)
    return bytes(buf[at + 4:at + 4 + n]).decode("utf-8"), at + 4 + n


def _string_map(buf: memoryview, at: int) -> tuple[dict, int]:
    (size,) = struct.unpack_from("<I", buf, at)
    end, at, out = at + 4 + size, at + 4, {}
    while at < end:
        key, at = _string(buf, at)
        out[key], at = _string(buf, at)
    return out, end


def _records(buf: memoryview, salvage: Salvage, in_chunk: bool) -> None:
    """Read the records of ``buf`` (a file's data section or a chunk's records) into ``salvage``; a record cut off
    ends the scan (``salvage.stop``), and outside a chunk ``salvage.used_bytes`` marks the last complete one."""
    at = 0
    while at < len(buf):
        if at + 9 > len(buf):
            salvage.stop = "a record cut off"
            return
        op = buf[at]
        (length,) = struct.unpack_from("<Q", buf, at + 1)
        body_at, end = at + 9, at + 9 + length
        if end > len(buf):
            salvage.stop = "a record cut off"
            return
        body = buf[body_at:end]
        if op == OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, p = _string(body, 2)
            encoding, p = _string(body, p)
            (n,) = struct.unpack_from("<I", body, p)
            salvage.schemas[sid] = (name, encoding, bytes(body[p + 4:p + 4 + n]))
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, p = _string(body, 4)
            encoding, p = _string(body, p)
            metadata, _ = _string_map(body, p)
            salvage.channels[cid] = (sid, topic, encoding, metadata)
        elif op == OP_MESSAGE:
            cid, _seq, log_time, _publish_time = struct.unpack_from("<HIQQ", body, 0)
            salvage.messages.append((cid, log_time, bytes(body[22:])))
        elif op == OP_CHUNK and not in_chunk:
            _start, _end, size, crc = struct.unpack_from("<QQQI", body, 0)
            compression, p = _string(body, 28)
            (n,) = struct.unpack_from("<Q", body, p)
            records = body[p + 8:p + 8 + n]
            if compression:
                salvage.stop = f"a chunk compressed with {compression!r} (mrnav never compresses)"
                return
            if len(records) != size or (crc and zlib.crc32(records) != crc):
                salvage.stop = "a chunk whose checksum fails"
                return
            _records(records, salvage, in_chunk=True)
        elif op in (OP_DATA_END, OP_FOOTER) and not in_chunk:
            return  # the file was closed after all
        at = end
        if not in_chunk:
            salvage.used_bytes = int(end)


def salvage_mcap(path: Path) -> Salvage:
    """Every complete record of the MCAP file ``path`` (see :class:`Salvage`).

    Raises
    ------
    RecoverError
        For a file that is not an MCAP of the ros2 profile.
    """
    data = Path(path).read_bytes()
    if not data:
        raise RecoverError(f"{path} is empty: the launcher was killed before any of the bag reached the disk (its "
                           f"records go there every 2 s); there is nothing to recover")
    if not data.startswith(MAGIC):
        raise RecoverError(f"{path}: not an MCAP file (no MCAP magic at its start)")
    buf = memoryview(data)
    salvage = Salvage(total_bytes=len(data))
    at = len(MAGIC)
    if len(buf) < at + 9 or buf[at] != OP_HEADER:
        raise RecoverError(f"{path}: the MCAP header is missing or cut off")
    (length,) = struct.unpack_from("<Q", buf, at + 1)
    profile, _ = _string(buf[at + 9:at + 9 + length], 0)
    if profile != "ros2":
        raise RecoverError(f"{path}: an MCAP of profile {profile!r}, not a rosbag2 (ros2)")
    start = at + 9 + length
    _records(buf[start:], salvage, in_chunk=False)
    salvage.used_bytes += start
    return salvage


def _offered_qos(metadata: dict) -> list:
    """The publishers' QoS that a channel's ``offered_qos_profiles`` metadata names (as rosbags reads it)."""
    from rosbags.interfaces import QosDurability, QosReliability
    from rosbags.rosbag2.storage_mcap import get_qos

    from mrnav_sim.record.bag_file import OfferedQos

    text = metadata.get("offered_qos_profiles", "")
    try:
        profiles = get_qos(text.encode()) if text else []
    except Exception:  # a profile this rosbags cannot read: the topic is kept with the default QoS
        profiles = []
    return [OfferedQos(reliable=q.reliability != QosReliability.BEST_EFFORT,
                       transient_local=q.durability == QosDurability.TRANSIENT_LOCAL, depth=max(1, int(q.depth)))
            for q in profiles]


def _run_data(run_dir: Path) -> tuple[str, dict, Optional[int]]:
    """(The scenario's text for the bag, self-contained; the planner's report; the index of its map's first block
    among its obstacles) from the run folder."""
    import yaml

    from mrnav_sim.model.scenario import ScenarioError, load_scenario, self_contained

    scenario_file = run_dir / "scenario.yaml"
    if not scenario_file.is_file():
        raise RecoverError(f"{run_dir}: no scenario.yaml beside the bag (a run of bringup before 2026-12-15 does not "
                           f"have one): the bag's messages alone cannot say what was run")
    try:
        scenario = load_scenario(scenario_file)
    except ScenarioError as exc:
        raise RecoverError(f"{scenario_file}: {exc}") from None
    plan_file = run_dir / "plan.json"
    try:
        plan_report = json.loads(plan_file.read_text()) if plan_file.is_file() else {}
    except (OSError, ValueError):
        plan_report = {}  # the planner was killed while writing it: the report goes without the plan's figures
    return yaml.safe_dump(self_contained(scenario), sort_keys=False), plan_report, scenario.map_from


@dataclass
class Recovered:
    """What :func:`recover_run_bag` did: messages and topics written, bytes of the file used, why it stopped."""

    messages: int
    topics: int
    used_bytes: int
    total_bytes: int
    stop: str
    unclosed: Path


def recover_run_bag(run_dir: Path) -> Recovered:
    """Make the never-closed bag of the run folder ``run_dir`` whole (see the module docstring).

    Raises
    ------
    RecoverError
        No never-closed bag there, an earlier recovery's ``bag.unclosed/`` in the way, a file that is no rosbag2
        MCAP, or no ``scenario.yaml`` in the run folder.
    """
    from mrnav_sim.record.bag_file import BagWriter
    from mrnav_sim.record.bag_run import write_run_data
    from mrnav_sim.record.bag_types import UnknownMessageType

    run_dir = Path(run_dir)
    bag = run_dir / "bag"
    mcap = bag / "bag.mcap"
    if (bag / "metadata.yaml").is_file():
        raise RecoverError(f"{bag}: the bag was closed (it has its metadata.yaml); there is nothing to recover")
    if not mcap.is_file():
        raise RecoverError(f"{run_dir}: no bag/bag.mcap of a run of bringup here")
    kept = run_dir / UNCLOSED
    if kept.exists():
        raise RecoverError(f"{kept} exists (an earlier recovery?); move it away first")
    scenario_text, plan_report, map_from = _run_data(run_dir)
    salvage = salvage_mcap(mcap)
    if not salvage.messages:
        raise RecoverError(f"{mcap}: no complete message record in its {salvage.total_bytes} bytes (the launcher was "
                           f"killed within the first seconds of the bag); there is nothing to recover")
    scratch = run_dir / ".bag.recovering"  # the new bag is built as scratch/bag (its file then is bag.mcap, as ever)
    if scratch.exists():
        shutil.rmtree(scratch)  # a recovery that was itself cut off
    scratch.mkdir()
    building = scratch / "bag"
    writer = BagWriter(building)
    topics, skipped = {}, set()
    for cid, (sid, topic, _encoding, metadata) in salvage.channels.items():
        msgtype = salvage.schemas.get(sid, ("",))[0]
        try:
            writer.add_topic(topic, msgtype, _offered_qos(metadata))
            topics[cid] = topic
        except UnknownMessageType:
            skipped.add(topic)
    written = 0
    for cid, stamp, data in salvage.messages:
        topic = topics.get(cid)
        if topic is not None:
            writer.write(topic, stamp, data)
            written += 1
    run = {"failures": {"mission": KILLED}, "node_exits": None, "node_peak_rss_mb": None, "node_cpu_s": None,
           "wall_time_s": None, "recovered": True}
    write_run_data(writer, scenario_text, plan_report, run, None, map_from=map_from)
    writer.close()
    bag.rename(kept)
    building.rename(bag)
    scratch.rmdir()
    stop = salvage.stop + (f"; topics without a definition left out: {', '.join(sorted(skipped))}" if skipped else "")
    return Recovered(messages=written, topics=len(topics), used_bytes=salvage.used_bytes,
                     total_bytes=salvage.total_bytes, stop=stop, unclosed=kept)
