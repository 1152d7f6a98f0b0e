"""A bag recorder in a process of its own, for tests/test_stalled_recorder.py (run as a script, not collected).

``python stalled_recorder.py BAG_DIR SAMPLE_TIME LAST_STEP TOPIC...``: records every published topic with the
launcher's :class:`mrnav_sim.record.bag_recorder.BagRecorder` (per topic, no batches: as with ``--compose none``)
into ``BAG_DIR`` on the ``ROS_DOMAIN_ID`` of its environment. Prints ``ready`` once each TOPIC has a first message
recorded, then records until each TOPIC holds every step from its first one to LAST_STEP (stamp / SAMPLE_TIME, from
the CDR header; or until SIGINT), closes the bag, prints ``done`` and exits 0.
"""
from __future__ import annotations

import signal
import struct
import sys
import time
from pathlib import Path

import rclpy
import rclpy.signals
from rclpy.executors import SingleThreadedExecutor

from mrnav_sim.record.bag_file import BagWriter
from mrnav_sim.record.bag_recorder import BagRecorder

DISCOVER_S = 0.2  # [s] between two looks for new topics


def main(argv: list[str]) -> int:
    out, sample_time, last_step, wanted = Path(argv[0]), float(argv[1]), int(argv[2]), argv[3:]
    interrupted = []
    signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)  # SIGINT: the handler above
    node = rclpy.create_node("stalled_recorder", start_parameter_services=False)
    writer = BagWriter(out)
    steps: dict[str, set[int]] = {t: set() for t in wanted}
    write = writer.write

    def write_and_note(topic, stamp, data):
        if topic in steps:
            sec, nanosec = struct.unpack_from("<iI", data, 4)  # the header stamp (Clock: its clock)
            steps[topic].add(round((sec + nanosec * 1e-9) / sample_time))
        write(topic, stamp, data)

    writer.write = write_and_note
    recorder = BagRecorder(node, writer, batches=False)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    ready = False
    last = 0.0
    while not interrupted:
        if time.monotonic() - last >= DISCOVER_S:
            recorder.discover()
            last = time.monotonic()
        executor.spin_once(timeout_sec=0.02)
        if not ready and all(steps.values()):
            ready = True
            print("ready", flush=True)
        if ready and all(s.issuperset(range(min(s), last_step + 1)) for s in steps.values()):
            break
    recorder.close()
    print("done", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
