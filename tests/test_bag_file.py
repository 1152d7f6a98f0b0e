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
