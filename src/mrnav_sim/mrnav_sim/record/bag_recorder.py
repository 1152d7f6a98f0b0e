"""Record every topic of the graph into a rosbag2 (MCAP) from raw subscriptions (ROS adapter).

The recorder is a node in the launcher's process. :meth:`BagRecorder.discover`, called
periodically, subscribes to each topic that has a publisher on the graph and is not yet
recorded (so topics that later nodes add are recorded too), with ``raw=True``: callbacks get
the CDR bytes as they came off the wire and hand them to :class:`mrnav_sim.record.bag_file.BagWriter`
unchanged, so recording costs no deserialisation. The subscription QoS follows the
publishers as ``ros2 bag record`` does (transient local when every publisher is, so latched
plans are recorded; best effort when any publisher is), with a deep history (1000) so a burst
of lockstep steps is not lost. Receive times are wall-clock nanoseconds since the epoch, as
``ros2 bag record`` stamps them. ``/parameter_events``, the step bridge's batches and the batched step
records (``/mrnav/fleet_steps``) are left out.
"""
from __future__ import annotations

import time
from typing import Iterable

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mrnav_sim.record.bag_file import BagWriter, OfferedQos
from mrnav_sim.record.bag_types import UnknownMessageType
from mrnav_sim.ros import topics
from mrnav_sim.ros.step_bridge import BRIDGE_TOPICS

EXCLUDED = frozenset({"/parameter_events", *BRIDGE_TOPICS.values(), topics.FLEET_STEPS})
"""Topics never recorded (the step bridge's batches repeat the per-robot topics, the batched step records
``/mrnav/fleet_step``; both of those are recorded)."""
DEPTH = 1000
"""History depth of the recording subscriptions."""
ANSWERS = (topics.WHEEL_CMD, topics.TRACKING_ERROR)
"""Per-robot topics with one message per odometry sample of the robot (its controller's answer)."""


class BagRecorder:
    """Raw subscriptions of ``node`` to every published topic, written into ``writer``."""

    def __init__(self, node: Node, writer: BagWriter, exclude: Iterable[str] = EXCLUDED) -> None:
        self.node = node
        self.writer = writer
        self.last_message = time.monotonic()  # [s] monotonic clock of the last message taken (to drain before a stop)
        self.exclude = set(exclude)
        self.skipped: dict[str, str] = {}  # topic -> why it is not recorded
        self._subs: dict[str, object] = {}

    @property
    def topics(self) -> set[str]:
        """Topics being recorded."""
        return set(self._subs)

    def discover(self) -> list[str]:
        """Subscribe to the published topics not yet recorded; return the new ones."""
        from mrnav_sim.inspect.cli import InspectError, choose_qos_settings, import_message_class

        new = []
        for name, types in self.node.get_topic_names_and_types():
            if name in self._subs or name in self.exclude or name in self.skipped:
                continue
            pubs = self.node.get_publishers_info_by_topic(name)
            if not pubs:
                continue
            if len(types) != 1:
                self.skipped[name] = f"more than one type ({', '.join(types)})"
                continue
            offered = [OfferedQos(reliable=p.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                                  transient_local=p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                                  depth=max(1, int(p.qos_profile.depth))) for p in pubs]
            try:
                cls = import_message_class(types[0])
                self.writer.add_topic(name, types[0], offered)
            except (InspectError, UnknownMessageType) as exc:
                self.skipped[name] = str(exc)
                continue
            reliable, latched = choose_qos_settings([(q.reliable, q.transient_local) for q in offered])
            qos = QoSProfile(depth=DEPTH, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            self._subs[name] = self.node.create_subscription(
                cls, name, lambda data, name=name: self._on_raw(name, data), qos, raw=True)
            new.append(name)
        return new

    def unanswered(self, skip: Iterable[str] = ()) -> list[str]:
        """Recorded topics that answer a robot's odometry (``/<robot>/wheel_cmd``, ``/<robot>/tracking_error``: a
        controller publishes one of each per odometry sample it takes) holding fewer messages than that robot's
        ``/<robot>/odom``: the answers still on their way (from another host, at the end of a run). Robots named in
        ``skip`` (a controller that failed) are left out."""
        counts = self.writer.counts
        skipped = {f"/{r}" for r in skip}
        out = []
        for name in sorted(counts):  # every topic of the bag, however it is taken
            ns, _, leaf = name.rpartition("/")
            if leaf != topics.ODOM or not ns or ns in skipped:
                continue
            out += [f"{ns}/{t}" for t in ANSWERS if f"{ns}/{t}" in counts and counts[f"{ns}/{t}"] < counts[name]]
        return out

    def _on_raw(self, topic: str, data: bytes) -> None:
        self.last_message = time.monotonic()
        if not self.writer.closed:
            self.writer.write(topic, time.time_ns(), data)

    def close(self) -> None:
        """Stop recording: drop the subscriptions and finish the bag."""
        for sub in self._subs.values():
            self.node.destroy_subscription(sub)
        self._subs.clear()
        self.writer.close()
