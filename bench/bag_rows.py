#!/usr/bin/env python3
"""Benchmark of the bag recorder's work per batch: a batch's rows as CDR bytes, and their MCAP records.

Run from the repository root::

    .venv/bin/python bench/bag_rows.py [--robots 100] [--batches 300]

Part (a), serialisation: one 100-row batch of each lane the recorder takes from the containers (odometry,
commands, tracking errors), as the recorder receives it (rclpy-serialised and deserialised), re-made into the
per-robot messages' CDR bytes by :class:`mrnav_sim.record.batch_rows.RowSerializer` two ways on the same
batch: ``row_by_row`` (one ``struct.pack_into`` copy of a template per row, the recorder until 2026-12-14) and
``rows`` (every row at once with numpy); the two outputs are checked to be the same bytes.

Part (b), storage: the same 100-row batches (odometry-sized rows, 100 topics) written into a bag by
:class:`mrnav_sim.record.bag_file.BagWriter` two ways: ``write`` once per message (what ``rosbags`` does itself,
with its own chunk closing) and ``write_many`` once per batch (:mod:`mrnav_sim.record.mcap_chunks`); the two MCAP
files are checked to read back the same messages.

Prints Markdown tables (median of 5 repeats, microseconds per 100-row batch) and the machine load: measurements
on a machine shared with other work, not assertions.
"""
from __future__ import annotations

import argparse
import os
import platform
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 5


def _batches(robots: list[str]):
    """One deserialised batch of each lane, as a recorder takes it."""
    from mrnav_msgs.msg import TrackingError, WheelVelocities
    from rclpy.serialization import deserialize_message, serialize_message

    from mrnav_sim.ros import topics
    from mrnav_sim.ros.batch_codec import OdometryCodec, TrackingErrorCodec, WheelVelocitiesCodec
    from mrnav_sim.ros.ros_conversions import time_msg
    from mrnav_sim.sim.sim_node import SimNode

    rng = random.Random(7)
    made = {}
    odom, cmds, errs = OdometryCodec.Rows(), WheelVelocitiesCodec.Rows(), TrackingErrorCodec.Rows()
    for i, robot in enumerate(robots):
        odom.add(robot, SimNode._fill(OdometryCodec.new_message(robot), time_msg(1.2),
                                      [rng.uniform(0, 20), rng.uniform(0, 20), rng.uniform(-3, 3)], 0.3, 0.1))
        cmd = WheelVelocities(left=rng.uniform(-1, 1), right=rng.uniform(-1, 1))
        cmd.header.stamp, cmd.header.frame_id = time_msg(1.2), topics.base_frame(robot)
        cmds.add(robot, cmd)
        err = TrackingError(**{name: rng.uniform(-1, 1) for name in TrackingErrorCodec.VALUES})
        err.header.stamp, err.header.frame_id = time_msg(1.2), topics.MAP_FRAME
        errs.add(robot, err)
    for codec, rows in ((OdometryCodec, odom), (WheelVelocitiesCodec, cmds), (TrackingErrorCodec, errs)):
        made[codec] = deserialize_message(serialize_message(rows.message()), codec.batch_type)
    return made


def _median_us(fn, number: int) -> float:
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t) / number * 1e6)
    return statistics.median(times)


def serialisation(robots: list[str], number: int) -> list[str]:
    from mrnav_sim.record.batch_rows import RowSerializer

    out = ["| lane (batch of %d rows) | row by row [us] | all rows at once [us] | ratio |" % len(robots),
           "|---|---|---|---|"]
    for codec, batch in _batches(robots).items():
        serializer = RowSerializer(codec)
        for robot in robots:
            serializer.prepare(robot)
        assert serializer.rows(batch) == serializer.row_by_row(batch), "the two ways differ"
        slow = _median_us(lambda: serializer.row_by_row(batch), number)
        fast = _median_us(lambda: serializer.rows(batch), number)
        out.append(f"| {codec.msg_type.__name__} | {slow:.0f} | {fast:.0f} | {slow / fast:.1f}x |")
    return out


def storage(robots: list[str], number: int) -> list[str]:
    from rosbags.rosbag2 import Reader

    from mrnav_sim.record.bag_file import BagWriter

    topics = [f"/{robot}/odom" for robot in robots]
    datas = [b"\x00\x01\x00\x00" + bytes([i % 251]) * 720 for i in range(len(robots))]  # an Odometry's 724 bytes
    results, read = {}, {}
    with tempfile.TemporaryDirectory(prefix="mrnav-bag-rows-") as tmp:
        for many in (False, True):
            times = []
            for r in range(REPEATS):
                path = Path(tmp) / f"{'many' if many else 'one'}{r}"
                writer = BagWriter(path)
                if not many:  # rosbags alone: its Writer.write and its own chunk closing
                    writer._direct = writer._bulk = False
                    writer._writer.storage.__dict__.pop("close_chunk", None)
                for topic in topics:
                    writer.add_topic(topic, "nav_msgs/msg/Odometry")
                t = time.perf_counter()
                for k in range(number):
                    if many:
                        writer.write_many(topics, 1_000_000 + k, datas)
                    else:
                        for topic, data in zip(topics, datas):
                            writer.write(topic, 1_000_000 + k, data)
                times.append((time.perf_counter() - t) / number * 1e6)  # the chunks closed so far included
                writer.close()  # (metadata.yaml: the same either way, left out)
            results[many] = statistics.median(times)
            with Reader(path) as reader:
                read[many] = [(c.topic, ts, bytes(d)) for c, ts, d in reader.messages()]
    assert read[False] == read[True], "the two bags read back differently"
    return [f"| storage of {number} batches of {len(robots)} rows (the chunks closed meanwhile included) "
            "| message by message [us] | a batch at once [us] | ratio |", "|---|---|---|---|",
            f"| per batch | {results[False]:.0f} | {results[True]:.0f} | {results[False] / results[True]:.1f}x |"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=100, help="rows per batch")
    ap.add_argument("--batches", type=int, default=300, help="batches per repeat")
    args = ap.parse_args(argv)
    if args.robots < 1 or args.batches < 1:
        print("bag_rows: --robots and --batches must be >= 1", file=sys.stderr)
        return 2
    robots = [f"r{i:03d}" for i in range(args.robots)]
    print(f"machine: {os.cpu_count()} cores, Python {platform.python_version()}, load average "
          f"{os.getloadavg()[0]:.2f} at the start", flush=True)
    print("\n".join(serialisation(robots, args.batches)), "", sep="\n", flush=True)
    print("\n".join(storage(robots, args.batches)), flush=True)
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
