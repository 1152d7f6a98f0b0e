"""The bag writer's metadata: message counts, starting time and duration as ``ros2 bag info`` reads them."""
from __future__ import annotations

import yaml
from rosbags.rosbag2 import Reader

from mrnav_sim.record.bag_file import BagWriter, OfferedQos


def _clock_cdr(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock in little-endian CDR: encapsulation header, then builtin_interfaces/Time."""
    return b"\x00\x01\x00\x00" + sec.to_bytes(4, "little", signed=True) + nanosec.to_bytes(4, "little")


def test_starting_time_and_duration_follow_the_receive_times(tmp_path):
    stamps = [1_700_000_000_500_000_000, 1_700_000_000_100_000_000, 1_700_000_002_600_000_000]  # not in order
    w = BagWriter(tmp_path / "bag")
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock", [OfferedQos(reliable=False)])
    w.add_topic("/other", "rosgraph_msgs/msg/Clock")
    for i, ns in enumerate(stamps):
        w.write("/clock" if i < 2 else "/other", ns, _clock_cdr(i, 0))
    w.close()
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 3
    assert info["ros_distro"] == "jazzy"
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(stamps)
    assert info["duration"]["nanoseconds"] == max(stamps) - min(stamps)
    per_file = info["files"][0]
    assert per_file["starting_time"]["nanoseconds_since_epoch"] == min(stamps)
    assert per_file["message_count"] == 3
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {"/clock": 2, "/other": 1} == w.counts
    with Reader(tmp_path / "bag") as reader:
        assert (reader.start_time, reader.end_time) == (min(stamps), max(stamps) + 1)  # rosbags: end is exclusive
        assert sorted(ts for _, ts, _ in reader.messages()) == sorted(stamps)


def _odom_like(i: int) -> bytes:
    """A CDR payload of ``i``-dependent length and content (the writer stores bytes as given)."""
    return b"\x00\x01\x00\x00" + bytes((i * 7 + k) % 251 for k in range(40 + i % 13))


def _write_both_ways(root, batches, many: bool):
    """A bag of ``batches`` [(receive time, [(topic, data)])]: with ``write_many``, or message by message through
    ``rosbags`` alone (its ``Writer.write`` and its own chunk closing: the reference)."""
    w = BagWriter(root)
    if not many:
        w._direct = w._bulk = False
        del w._writer.storage.close_chunk  # rosbags' own again
    topics = sorted({t for batch in batches for t, _ in batch[1]})
    for t in topics:
        w.add_topic(t, "rosgraph_msgs/msg/Clock")
    for stamp, rows in batches:
        if many:
            w.write_many([t for t, _ in rows], stamp, [d for _, d in rows])
        else:
            for t, d in rows:
                w.write(t, stamp, d)
    w.close()
    return w


def test_writing_a_batch_at_once_makes_the_same_bag(tmp_path):
    """``write_many`` (a batch's rows in one go, chunk indexes from numpy) writes the very file that ``rosbags``
    writes message by message."""
    batches = [(1_700_000_000_000_000_000 + 100_000_000 * k,
                [(f"/r{i:02d}/odom", _odom_like(i + k)) for i in range(30) if (i + k) % 7])  # some robots missing
               for k in range(20)]
    batches.append((1_700_000_000_050_000_000, []))  # an empty batch changes nothing
    one = _write_both_ways(tmp_path / "one" / "bag", batches, many=False)  # the same folder name: the MCAP
    many = _write_both_ways(tmp_path / "many" / "bag", batches, many=True)  # keeps it in its metadata
    assert many._bulk  # the bulk path was taken (rosbags as pinned in requirements.lock)
    assert (tmp_path / "many" / "bag" / "bag.mcap").read_bytes() == (tmp_path / "one" / "bag" / "bag.mcap").read_bytes()
    assert many.counts == one.counts and sum(one.counts.values()) == sum(len(rows) for _, rows in batches)
    meta = [(tmp_path / n / "bag" / "metadata.yaml").read_text() for n in ("one", "many")]
    assert meta[0] == meta[1]


def test_batches_over_several_chunks_read_back_in_order(tmp_path):
    """More than one MCAP chunk (1 MiB each): every message reads back, per topic in the order written."""
    payload = [b"\x00\x01\x00\x00" + bytes([i]) * 3000 for i in range(50)]
    batches = [(1_000 + k, [(f"/r{i:02d}/odom", payload[(i + k) % 50]) for i in range(50)]) for k in range(20)]
    _write_both_ways(tmp_path / "bag", batches, many=True)
    assert (tmp_path / "bag" / "bag.mcap").stat().st_size > 2 * 2 ** 20  # so three chunks or more (1 MiB each)
    with Reader(tmp_path / "bag") as reader:
        got = [(c.topic, ts, bytes(d)) for c, ts, d in reader.messages()]
    assert len(got) == 1000
    for i in range(50):
        topic = f"/r{i:02d}/odom"
        assert [(ts, d) for t, ts, d in got if t == topic] == [(1_000 + k, payload[(i + k) % 50]) for k in range(20)]
