"""Record every topic of the graph into a rosbag2 (MCAP) from raw subscriptions (ROS adapter).

The recorder is a node in the launcher's process, spun on a thread and executor of its own
(:mod:`mrnav_sim.record.recorder_thread`). :meth:`BagRecorder.discover`, called
periodically, subscribes to each topic that has a publisher on the graph and is not yet
recorded (so topics that later nodes add are recorded too), with ``raw=True``: callbacks get
the CDR bytes as they came off the wire and hand them to :class:`mrnav_sim.record.bag_file.BagWriter`
unchanged, so recording costs no deserialisation. The subscription QoS follows the
publishers as ``ros2 bag record`` does (transient local when every publisher is, so latched
plans are recorded; best effort when any publisher is), with a deep history (``DEPTH``, 2000) so a burst
of lockstep steps is not lost. Receive times are wall-clock nanoseconds since the epoch, as
``ros2 bag record`` stamps them. ``/parameter_events``, the step bridge's batches and the batched step
records (``/mrnav/fleet_steps``) are left out.

*Per-robot topics from batches.* A container batches each robot's ``odom``, ``ground_truth``, ``wheel_cmd`` and
``tracking_error`` for its readers (:mod:`mrnav_sim.ros.step_bridge`: one ``/mrnav/bridge/<topic>`` message per
loop round and topic). The recorder subscribes those batch topics at its first :meth:`discover`, and a
per-robot topic whose every publisher sits in a DDS participant that publishes the topic's batches (told by the
GID prefix, the participant's GUID prefix with Fast DDS), while the recorder's batch subscription is matched,
is not subscribed at all: each row of its batches is written into the bag under the per-robot topic, as that
topic's message type and CDR serialisation (:class:`mrnav_sim.record.batch_rows.RowSerializer`), with the
publishers' QoS in the metadata as before. The container then sends no per-robot DDS copy for the recorder
(hundreds per step with 100 robots). The receive time of those rows is the batch's. Anything else (no batch
publisher, another DDS vendor, a publisher outside a container) is subscribed per topic as above. Until the
first message of such a topic arrives (before simulated time starts) the choice is made anew at every
:meth:`discover` (a batch publisher is often discovered after the per-robot ones); afterwards, when the graph's
nodes change, a topic taken from batches that gains a publisher outside a batching participant (a controller
started anew by hand) is subscribed per topic from then on (its batch rows are then ignored; what was sent in
the 50 ms the container needs to see the new reader may be missing). ``batches=False``
(``MRNAV_BAG_BATCHES=0``) subscribes every topic, as before.
"""
from __future__ import annotations

import struct
import time
from typing import Iterable, Optional

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mrnav_sim.record.bag_file import BagWriter, OfferedQos
from mrnav_sim.record.bag_types import UnknownMessageType
from mrnav_sim.ros import topics
from mrnav_sim.ros.step_bridge import CODECS, LANE_TOPICS

EXCLUDED = frozenset({"/parameter_events", *LANE_TOPICS.values(), topics.FLEET_STEPS})
"""Topics never recorded (the step bridge's batches repeat the per-robot topics, the batched step records
``/mrnav/fleet_step``; both of those are recorded)."""
EXCLUDED_ROBOT_TOPICS = frozenset({topics.CMD_VEL})
"""Per-robot topics (``/<robot>/<name>``) never recorded: ``cmd_vel`` repeats ``wheel_cmd`` as body velocities, and
its controllers publish it only while subscribed (a recorder's subscription would make every controller send it)."""
DEPTH = topics.RECORD.depth
"""History depth of the recording subscriptions: that of the per-step writers (2000). A reader's KEEP_LAST history
drops its oldest sample not yet taken when it is full, so a shallower one than the writer's would throw away what
the writer repaired after a stall (at 1000, a 1 s stall of the launcher once cost 104 steps of every robot's
batched commands, the first ones of the stall; docs/benchmarks/graph.md "Missions beyond 2000 steps")."""
IDLE_TOPICS = frozenset({"/clock", topics.SIM_STATUS, "/rosout"})
"""Topics that go on while simulated time is paused (the simulator republishes ``/clock`` and its status every
``idle_period``, 0.2 s; log lines): recorded, but not counted in :attr:`BagRecorder.last_message`, else the drain
at the end never sees a quiet spell and waits its whole ``BAG_DRAIN_S``."""
ANSWERS = (topics.WHEEL_CMD, topics.TRACKING_ERROR)
"""Per-robot topics with one message per odometry sample of the robot (its controller's answer)."""
ANSWERS_REPEATS = frozenset({topics.WHEEL_CMD})
"""Those of ``ANSWERS`` a controller also sends for a repeated odometry sample (the simulator re-sends a step whose
command is late; the controller answers it with its last command, and no tracking error)."""
CDR_STAMP = slice(4, 12)
"""Bytes of a little-endian CDR message that starts with a std_msgs/Header: its stamp (sec, nanosec)."""
PARTICIPANT_PREFIX = 12
"""Bytes of an endpoint's GID that name its DDS participant (the GUID prefix, Fast DDS)."""
FASTDDS_VENDOR = b"\x01\x0f"


def participant_of(gid) -> Optional[bytes]:
    """The participant (GUID prefix) of an endpoint's GID, or None when the vendor's layout is unknown."""
    raw = bytes(gid)
    return raw[:PARTICIPANT_PREFIX] if len(raw) >= 16 and raw[:2] == FASTDDS_VENDOR else None


def _lane_of(topic: str, types: list[str]) -> Optional[str]:
    """The batched lane (``odom``...) of a per-robot topic ``/<robot>/<lane>`` of the lane's type, else None."""
    parts = topic.split("/")
    if len(parts) != 3 or parts[0] or not parts[1] or parts[2] not in LANE_TOPICS or len(types) != 1:
        return None
    msg_type = CODECS[parts[2]].msg_type
    return parts[2] if types[0] == f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}" else None


def _offered(pubs) -> list[OfferedQos]:
    """The QoS offered by each publisher (rclpy TopicEndpointInfo), as the bag keeps it."""
    return [OfferedQos(reliable=p.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                       transient_local=p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                       depth=max(1, int(p.qos_profile.depth))) for p in pubs]


class BagRecorder:
    """Raw subscriptions of ``node`` to every published topic, written into ``writer``; with ``batches`` the
    per-robot step topics of containers are taken from their batches (see the module docstring)."""

    def __init__(self, node: Node, writer: BagWriter, exclude: Iterable[str] = EXCLUDED, batches: bool = True) -> None:
        from mrnav_sim.record.batch_rows import RowSerializer

        self.node = node
        self.writer = writer
        self.last_message = time.monotonic()  # [s] monotonic clock of the last message taken (to drain before a stop;
        # IDLE_TOPICS aside)
        self.exclude = set(exclude)
        self.skipped: dict[str, str] = {}  # topic -> why it is not recorded
        self._subs: dict[str, object] = {}
        self._types: dict[str, str] = {}     # topic -> its type, pkg/msg/Name
        self.batched: dict[str, str] = {}   # per-robot topic -> its lane, taken from batches
        self._robots: dict[str, dict[str, str]] = {lane: {} for lane in LANE_TOPICS}  # lane -> robot -> batched topic
        self._publishers: dict[str, int] = {}  # batched topic -> its publisher count when last looked at
        self.lane_traffic = False  # a lane message was taken: the topics' choices are final (see the docstring)
        self._nodes: frozenset = frozenset()  # the graph's nodes at the last discover
        store = getattr(writer, "typestore", None)  # to zero the rows' padding (a test's stand-in writer has none)
        self._rows = {leaf: RowSerializer(CODECS[leaf], store) for leaf in LANE_TOPICS} if batches else {}
        self._batch_subs: dict[str, object] = {}  # lane -> its batch subscription, made by the first discover()
        self.switched = 0  # per-robot topics first subscribed one by one, then taken from batches (seen later)
        self.repeats: dict[str, int] = {}  # odometry topic -> samples recorded with the stamp of the one before
        self._last_stamp: dict[str, object] = {}  # odometry topic -> the stamp of its last sample

    @property
    def topics(self) -> set[str]:
        """Topics being recorded (subscribed, or taken from batches)."""
        return set(self._subs) | set(self.batched)

    def discover(self) -> list[str]:
        """Subscribe to the published topics not yet recorded; return the new ones."""
        from mrnav_sim.inspect.cli import InspectError, import_message_class

        new = []
        if self._rows and not self._batch_subs:
            self._subscribe_batches()
        batching: dict[str, Optional[set]] = {}  # lane -> participants publishing its batches (asked once per call)
        # Once lane messages flow, a choice can only change with a new node (one call, instead of one per topic).
        nodes = frozenset(self.node.get_node_names_and_namespaces()) if self._batch_subs else frozenset()
        reconsider = not self.lane_traffic or nodes != self._nodes
        self._nodes = nodes
        for name, types in self.node.get_topic_names_and_types():
            if name in self.exclude or name in self.skipped or name.rpartition("/")[2] in EXCLUDED_ROBOT_TOPICS:
                continue
            lane = _lane_of(name, types) if self._batch_subs else None
            if name in self._subs or name in self.batched:
                if lane is not None and reconsider:
                    self._reconsider(name, lane, batching)
                continue
            pubs = self.node.get_publishers_info_by_topic(name)
            if not pubs:
                continue
            if len(types) != 1:
                self.skipped[name] = f"more than one type ({', '.join(types)})"
                continue
            offered = _offered(pubs)
            from_batches = lane is not None and self._from_batches(lane, pubs, batching)
            try:
                cls = None if from_batches else import_message_class(types[0])
                self.writer.add_topic(name, types[0], offered)
            except (InspectError, UnknownMessageType) as exc:
                self.skipped[name] = str(exc)
                continue
            self._types[name] = types[0]
            if from_batches:
                self._take_from_batches(name, lane, len(pubs))
            else:
                self._subscribe(name, cls, offered, lane)
            new.append(name)
        return new

    def _subscribe_batches(self) -> None:
        qos = QoSProfile(depth=DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        for leaf, batch_topic in LANE_TOPICS.items():
            self._batch_subs[leaf] = self.node.create_subscription(
                CODECS[leaf].batch_type, batch_topic, lambda batch, leaf=leaf: self._on_batch(leaf, batch), qos)

    def _take_from_batches(self, name: str, lane: str, publishers: int) -> None:
        robot = name.split("/")[1]
        self.batched[name] = lane
        self._robots[lane][robot] = name
        self._publishers[name] = publishers
        self._rows[lane].prepare(robot)  # its rows' template now, not in the mission's first step

    def _subscribe(self, name: str, cls: type, offered: list[OfferedQos], lane: Optional[str]) -> None:
        from mrnav_sim.inspect.cli import choose_qos_settings

        reliable, latched = choose_qos_settings([(q.reliable, q.transient_local) for q in offered])
        qos = QoSProfile(depth=DEPTH, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        on_raw = self._on_lane_raw if lane is not None else self._on_raw
        self._subs[name] = self.node.create_subscription(cls, name, lambda data, name=name: on_raw(name, data), qos,
                                                         raw=True)

    def _batching(self, lane: str, cache: dict) -> set:
        """The participants publishing ``lane``'s batches, when the recorder's batch subscription is matched."""
        if lane not in cache:
            pubs = self.node.get_publishers_info_by_topic(LANE_TOPICS[lane])
            owners = {participant_of(p.endpoint_gid) for p in pubs} - {None}
            matched = self._batch_subs[lane].get_publisher_count() >= len(pubs) > 0
            cache[lane] = owners if matched else set()
        return cache[lane]

    def _from_batches(self, lane: str, pubs, cache: dict) -> bool:
        """True when every publisher of a per-robot topic of ``lane`` is in a participant that batches it."""
        owners = self._batching(lane, cache)
        return bool(owners) and all(participant_of(p.endpoint_gid) in owners for p in pubs)

    def _reconsider(self, name: str, lane: str, cache: dict) -> None:
        """Take a topic from batches or per topic anew (see the module docstring)."""
        if name in self.batched:
            count = self.node.count_publishers(name)
            if count == self._publishers[name]:
                return  # nothing changed (cheaper to ask than every publisher's GID)
            self._publishers[name] = count
            pubs = self.node.get_publishers_info_by_topic(name)
            if pubs and not self._from_batches(lane, pubs, cache):
                from mrnav_sim.inspect.cli import import_message_class

                del self.batched[name]
                del self._robots[lane][name.split("/")[1]]
                self._subscribe(name, import_message_class(self._types[name]), _offered(pubs), lane)
        elif not self.lane_traffic:
            pubs = self.node.get_publishers_info_by_topic(name)
            if pubs and self._from_batches(lane, pubs, cache):
                self.node.destroy_subscription(self._subs.pop(name))
                self._take_from_batches(name, lane, len(pubs))
                self.switched += 1

    def unanswered(self, skip: Iterable[str] = ()) -> list[str]:
        """Recorded topics that answer a robot's odometry (``/<robot>/wheel_cmd``, ``/<robot>/tracking_error``: a
        controller publishes one of each per odometry sample it takes) holding fewer messages than that robot's
        ``/<robot>/odom``: the answers still on their way (from another host, at the end of a run). Robots named in
        ``skip`` (a controller that failed) are left out. A repeated odometry sample (the stamp of the one before,
        counted in :attr:`repeats`) is answered by a command only, so it is not waited for on ``tracking_error``."""
        counts = self.writer.counts
        skipped = {f"/{r}" for r in skip}
        out = []
        for name in sorted(counts):  # every topic of the bag, however it is taken
            ns, _, leaf = name.rpartition("/")
            if leaf != topics.ODOM or not ns or ns in skipped:
                continue
            samples = counts[name]
            distinct = samples - self.repeats.get(name, 0)  # a repeated sample gets a command, not a tracking error
            out += [f"{ns}/{t}" for t in ANSWERS if f"{ns}/{t}" in counts
                    and counts[f"{ns}/{t}"] < (samples if t in ANSWERS_REPEATS else distinct)]
        return out

    def _count_repeat(self, topic: str, stamp) -> None:
        """Count an odometry sample of ``topic`` stamped as the one before (see :meth:`unanswered`)."""
        if self._last_stamp.get(topic) == stamp:
            self.repeats[topic] = self.repeats.get(topic, 0) + 1
        self._last_stamp[topic] = stamp

    def _on_raw(self, topic: str, data: bytes) -> None:
        if topic not in IDLE_TOPICS:
            self.last_message = time.monotonic()
        if not self.writer.closed:
            self.writer.write(topic, time.time_ns(), data)

    def _on_lane_raw(self, topic: str, data: bytes) -> None:
        self.lane_traffic = True
        if topic.endswith("/" + topics.ODOM):
            self._count_repeat(topic, bytes(data[CDR_STAMP]))
        self._on_raw(topic, data)

    def _on_batch(self, lane: str, batch) -> None:
        """Write each row of a batch whose per-robot topic is taken from batches (the others are subscribed)."""
        self.last_message = time.monotonic()
        self.lane_traffic = True
        writer = self.writer
        if writer.closed:
            return
        stamp = time.time_ns()
        robots = self._robots[lane]
        if lane == topics.ODOM:
            for robot, sec, nanosec in zip(batch.robot_names, batch.stamp_sec, batch.stamp_nanosec):
                if robot in robots:
                    self._count_repeat(robots[robot], struct.pack("<iI", sec, nanosec))
        rows = self._rows[lane].rows(batch, robots)
        writer.write_many([robots[robot] for robot, _ in rows], stamp, [data for _, data in rows])

    def close(self) -> None:
        """Stop recording: drop the subscriptions and finish the bag."""
        for sub in (*self._subs.values(), *self._batch_subs.values()):
            self.node.destroy_subscription(sub)
        self._subs.clear()
        self._batch_subs.clear()
        self.writer.close()
