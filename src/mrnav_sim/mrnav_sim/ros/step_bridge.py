"""Step bridge: a split graph's per-step messages batched across the process boundary (ROS adapter).

When the graph is split over two processes (``bringup --only planner,sim`` on one host,
``--only controllers`` on another), every lockstep step otherwise crosses the boundary once per robot
and direction: each robot's ``/<robot>/odom`` to the controllers' container, each ``/<robot>/wheel_cmd``
back, each its own DDS send, take and executor round (issue 12: about 1 ms per step of the paper
mission's 3 robots). A :class:`StepBridge` in each container sends them as one message per step and
direction instead, and hands each row over in the process as if it had come on the per-robot topic:

- *taps*: the container's volatile publishers of ``/<robot>/odom`` and ``/<robot>/wheel_cmd`` that no node
  of the container subscribes (those are handed over by :mod:`mrnav_sim.ros.local_delivery`). Each
  message published is copied into the step's batch (while a peer bridge subscribes the batch topic),
  and the batch goes out once per container loop round (:meth:`StepBridge.flush`): one
  ``mrnav_msgs/OdometryBatch`` on ``/mrnav/bridge/odom``, one ``mrnav_msgs/WheelVelocitiesBatch`` on
  ``/mrnav/bridge/wheel_cmd`` (:mod:`mrnav_sim.ros.batch_codec`);
- *feeds*: the container's volatile subscriptions of those topics that no node of the container
  publishes. Rows of a peer's batch are given to their callbacks as per-robot message objects equal to
  the ones published on the other side.

The per-robot topics stay on the graph: publishers and subscriptions exist as before (``ros2 topic
info``, the simulator's start check, discovery), and a tapped publisher still publishes through DDS
while any subscription other than the bridged one is matched (the launchers' bag recorders,
``ros2 topic echo``).

*Batches first.* Every other DDS publish of the container's volatile topics in a loop round (``/clock``,
``/mrnav/fleet_step``, ``/mrnav/sim_status``, the per-robot copies for recorders...) is held back and sent
right after the round's batches, in order: those are for observers, and the peer's answer (the next step)
waits only for the batch. Without that, the simulator's step record to the launchers (about 0.15 ms) and
``/clock`` (an executor round of its own on the controllers' side, taken before the batch) lay on every
step's round trip. A round is a few hundred microseconds, so observers see the same messages in the same
order, that much later.

Taking over is negotiated robot by robot, so a bridge next to a peer without one (``MRNAV_STEP_BRIDGE=0``
there, or a simulator in its own process) changes nothing: a feed is switched to the batches on the
first batch row for its robot (its subscription is then taken off the executor, a sample already queued
for it is dropped: the batch carries the same one), and a tap stops its DDS copy for the bridged
subscription once the peer's batches of the *answering* lane carry that robot (odometry is answered by
commands and vice versa: the simulator's side, which sends a robot's odometry in batches, takes its
commands from batches, and the controllers' side likewise). A sample can thus arrive twice while a robot
switches, never late: a controller answers a repeated odometry stamp with its last command, the
simulator keeps one command per robot and step.

*For recorders.* A bag recorder (:mod:`mrnav_sim.record.bag_recorder`) takes the per-robot step topics from
batches instead of subscribing each robot's topic. So every container (on one host too: ``build(...,
peers=False)``, then without feeds or held sends) copies what its nodes publish on ``/<robot>/odom``,
``/<robot>/wheel_cmd``, ``/<robot>/ground_truth`` and ``/<robot>/tracking_error`` into the round's batch of that
topic (``LANE_TOPICS``: the two bridge topics and ``/mrnav/bridge/ground_truth``, ``/mrnav/bridge/tracking_error``)
while anyone subscribes the batch topic, including the messages handed over inside the process; the message
still goes where it went. Topics whose nodes publish only while listened to (``GATED``) count the batch's
readers as listeners, and then go through DDS only while the per-robot topic itself has a reader. A peer bridge
ignores rows of robots it has no subscription for. The batch publishers keep 2000 messages (``topics.RECORD``):
a recorder that falls behind must not lose any.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Iterable, Optional

from rclpy.qos import DurabilityPolicy

from mrnav_sim.ros import topics
from mrnav_sim.ros.batch_codec import OdometryCodec, TrackingErrorCodec, WheelVelocitiesCodec
from mrnav_sim.ros.subscriber_count import SubscriberCount

BRIDGE_TOPICS = {topics.ODOM: "/mrnav/bridge/odom", topics.WHEEL_CMD: "/mrnav/bridge/wheel_cmd"}
"""Per-robot topic (relative) -> the batch topic that carries it between bridges."""
RECORD_TOPICS = {topics.GROUND_TRUTH: "/mrnav/bridge/ground_truth",
                 topics.TRACKING_ERROR: "/mrnav/bridge/tracking_error"}
"""Per-robot topics batched for bag recorders only (no node takes them from batches)."""
LANE_TOPICS = {**BRIDGE_TOPICS, **RECORD_TOPICS}
"""Every batched per-robot topic (relative) -> its batch topic."""
CODECS = {topics.ODOM: OdometryCodec, topics.WHEEL_CMD: WheelVelocitiesCodec, topics.GROUND_TRUTH: OdometryCodec,
          topics.TRACKING_ERROR: TrackingErrorCodec}
GATED = frozenset({topics.GROUND_TRUTH, topics.TRACKING_ERROR})
"""Lanes whose nodes publish only while their publisher has a subscriber: a batch reader counts as one."""
ANSWERED_BY = {topics.ODOM: topics.WHEEL_CMD, topics.WHEEL_CMD: topics.ODOM}
"""The lane whose rows a peer sends back for a robot whose rows it takes from ours."""
ROW_HOOK = "mrnav_batch_row"
"""Attribute that a gated lane's per-robot publisher gets when its codec's rows take plain values
(``Rows.add_values``: ``tracking_error``). ``getattr(pub, ROW_HOOK)(sec, nanosec, values)`` copies one row into
the round's batch while a reader subscribes it, without a message object, and returns what the per-robot
message itself must still be published with (the publisher's own send, when a reader of the per-robot topic is
matched), else None. A node that publishes only while listened to (``GATED``) then builds its message only
for that reader: with 100 robots in lockstep, building one message per robot and step only to copy its
values into a batch cost about 5 us each."""


def _drop(_msg) -> None:
    """Callback of a switched subscription: a sample the executor had already queued is carried by a batch."""


def _robot_of(topic: str, leaf: str) -> Optional[str]:
    """``robot`` of a fully qualified ``/<robot>/<leaf>``, else None."""
    parts = topic.split("/")
    return parts[1] if len(parts) == 3 and parts[0] == "" and parts[2] == leaf and parts[1] else None


@dataclass
class Feed:
    """The container's subscriptions of one robot's per-robot topic, fed from batches once switched."""

    robot: str
    msg: Any                                          # the message object refilled for each row
    subs: list = field(default_factory=list)          # (owner, Node, Subscription)
    callbacks: list = field(default_factory=list)     # the subscriptions' own callbacks, in order
    switched: bool = False


class Lane:
    """One per-robot topic (``odom`` or ``wheel_cmd``) through the bridge: its taps, feeds and batches."""

    def __init__(self, leaf: str) -> None:
        self.leaf = leaf
        self.codec = CODECS[leaf]
        self.batch_topic = LANE_TOPICS[leaf]
        self.rows = self.codec.Rows()
        self.taps: list[tuple[Any, str, Any]] = []     # (owner, robot, Publisher)
        self.records: list[tuple[Any, str, Any]] = []  # (owner, robot, Publisher) copied into batches for readers only
        self.feeds: dict[str, Feed] = {}
        self.peer_robots: set[str] = set()            # robots whose rows a peer has sent on this lane
        self.taken: set[str] = set()                  # robots whose feeds were switched to batches (ever)
        self.publisher = None                         # the batch publisher (when there are taps)
        self.peers: Optional[SubscriberCount] = None  # peers subscribed to our batches
        self.subscription = None                      # the batch subscription (when there are feeds)


class StepBridge:
    """The taps and feeds of one container (see the module docstring); :meth:`build` makes it."""

    def __init__(self, node, lanes: dict[str, Lane]) -> None:
        self.node = node
        self.lanes = lanes
        self.sent = 0       # batches published
        self.received = 0   # batch rows handed to feeds
        self._held: deque = deque()  # (publish through DDS, message) held back until the round's batches are out

    @staticmethod
    def batch_publishers(node) -> dict:
        """Every lane's batch publisher on ``node`` (lane -> Publisher), made before the container's nodes.

        A bag recorder takes a per-robot topic from batches only once it knows that the topic's publishers sit in a
        participant that publishes the lane's batches; with the batch publishers made after 100 robots' nodes, it
        had subscribed hundreds of per-robot topics one by one during the start (each announced to the container,
        which matched it against its writers while it built its nodes), only to drop them again. Give them to
        :meth:`build`, which keeps those it uses and destroys the others.
        """
        return {leaf: node.create_publisher(CODECS[leaf].batch_type, batch_topic, topics.RECORD)
                for leaf, batch_topic in LANE_TOPICS.items()}

    @classmethod
    def build(cls, node, members: Iterable[tuple[Any, Any]], wired: Iterable[str] = (),
              peers: bool = True, publishers: Optional[dict] = None) -> Optional["StepBridge"]:
        """The bridge of the nodes ``members`` ((owner, rclpy Node) pairs), its batch endpoints on ``node``.

        Call it after the in-process hand-off is wired (``wired``: its topics, left alone) and before the
        nodes are added to an executor. ``peers``: a split graph's bridge (taps, feeds, batches first); False:
        batches for bag recorders only (*For recorders* in the module docstring). ``publishers``: the batch
        publishers made ahead (:meth:`batch_publishers`), used where a lane needs one, destroyed where not. Returns
        None when no per-robot topic leaves or enters the process and none is batched for recorders.
        """
        made = dict(publishers or {})
        members = list(members)
        # A topic published and subscribed in this process is not bridged (the hand-off's, or plain DDS).
        published = {pub.topic_name for _, member in members for pub in member.publishers}
        subscribed = {sub.topic_name for _, member in members for sub in member.subscriptions}
        inside = set(wired) | (published & subscribed)
        lanes = {leaf: Lane(leaf) for leaf in LANE_TOPICS}
        for owner, member in members:
            for lane in lanes.values():
                for pub in member.publishers:
                    robot = _robot_of(pub.topic_name, lane.leaf)
                    if (robot and pub.msg_type is lane.codec.msg_type
                            and pub.qos_profile.durability == DurabilityPolicy.VOLATILE):
                        bridged = peers and lane.leaf in BRIDGE_TOPICS and pub.topic_name not in inside
                        (lane.taps if bridged else lane.records).append((owner, robot, pub))
                if not peers or lane.leaf not in BRIDGE_TOPICS:
                    continue
                for sub in member.subscriptions:
                    robot = _robot_of(sub.topic_name, lane.leaf)
                    if (robot and sub.topic_name not in inside and not sub.raw
                            and sub.msg_type is lane.codec.msg_type
                            and sub.qos_profile.durability == DurabilityPolicy.VOLATILE):
                        feed = lane.feeds.setdefault(robot, Feed(robot, lane.codec.new_message(robot)))
                        feed.subs.append((owner, member, sub))
                        feed.callbacks.append(sub.callback)
        for leaf, pub in list(made.items()):
            if not (lanes[leaf].taps or lanes[leaf].records):
                node.destroy_publisher(made.pop(leaf))
        if not any(lane.taps or lane.feeds or lane.records for lane in lanes.values()):
            return None
        bridge = cls(node, lanes)
        tapped = set()
        for lane in lanes.values():
            if lane.taps or lane.records:
                lane.publisher = made.get(lane.leaf) or node.create_publisher(lane.codec.batch_type, lane.batch_topic,
                                                                              topics.RECORD)
                lane.peers = SubscriberCount(lane.publisher)
            for owner, robot, pub in lane.taps:
                bridge._tap(lane, robot, pub)
                tapped.add(id(pub))
            if lane.feeds:
                lane.subscription = node.create_subscription(
                    lane.codec.batch_type, lane.batch_topic, lambda batch, lane=lane: bridge._on_batch(lane, batch),
                    topics.STREAM)
        for _, member in members:
            for pub in member.publishers:
                if (peers and id(pub) not in tapped and pub.topic_name not in inside
                        and pub.qos_profile.durability == DurabilityPolicy.VOLATILE):
                    bridge._hold(pub)
        for lane in lanes.values():  # over the holds: a row is copied when published, its DDS send may wait
            for owner, robot, pub in lane.records:
                bridge._record(lane, robot, pub)
        return bridge

    def _tap(self, lane: Lane, robot: str, pub) -> None:
        publish_dds = pub.publish
        matched = SubscriberCount(pub)
        rows, peers, held = lane.rows, lane.peers, self._held
        answered = self.lanes[ANSWERED_BY[lane.leaf]].peer_robots

        def publish(msg) -> None:
            if isinstance(msg, bytes):  # serialised: for DDS only
                held.append((publish_dds, msg))
                return
            if peers.count():
                rows.add(robot, msg)
            if matched.count() > (1 if robot in answered else 0):
                held.append((publish_dds, msg))

        pub.publish = publish

    def _record(self, lane: Lane, robot: str, pub) -> None:
        """Copy ``pub``'s messages into ``lane``'s batches while a reader (a bag recorder) subscribes them.

        The message still goes where it went (the in-process hand-off, DDS). A gated lane's node publishes only
        while someone listens, so the batch's readers count as listeners of ``pub``; its DDS send is made only
        while a subscription of the per-robot topic itself is matched (``ros2 topic echo``).
        """
        publish_on, rows, readers = pub.publish, lane.rows, lane.peers
        gated = lane.leaf in GATED
        if gated:
            count = pub.get_subscription_count
            matched = SubscriberCount(SimpleNamespace(get_subscription_count=count))  # the topic's own readers
            pub.get_subscription_count = lambda: count() + readers.count()

        def publish(msg) -> None:
            if isinstance(msg, bytes):  # serialised: for DDS only
                publish_on(msg)
                return
            if readers.count():
                rows.add(robot, msg)
            if not gated or matched.count():
                publish_on(msg)

        pub.publish = publish
        if gated and hasattr(rows, "add_values"):
            def batch_row(sec: int, nanosec: int, values: tuple):
                if readers.count():
                    rows.add_values(robot, sec, nanosec, values)
                return publish_on if matched.count() else None

            setattr(pub, ROW_HOOK, batch_row)

    def _hold(self, pub) -> None:
        """Send ``pub``'s messages after the round's batches (see *Batches first* in the module docstring)."""
        publish_dds, held = pub.publish, self._held
        pub.publish = lambda msg: held.append((publish_dds, msg))

    def _on_batch(self, lane: Lane, batch) -> None:
        fill, feeds, seen = lane.codec.fill, lane.feeds, lane.peer_robots
        for j, robot in enumerate(batch.robot_names):
            seen.add(robot)
            feed = feeds.get(robot)
            if feed is None:
                continue
            if not feed.switched:
                self._switch(feed)
                lane.taken.add(robot)
            msg = fill(feed.msg, batch, j)
            self.received += 1
            for callback in feed.callbacks:
                callback(msg)

    @staticmethod
    def _switch(feed: Feed) -> None:
        """Take ``feed``'s subscriptions off the executor: from now on its robot's samples come in batches."""
        feed.switched = True
        for _, node, sub in feed.subs:
            sub.callback = _drop
            if sub in node._subscriptions:
                node._subscriptions.remove(sub)
            node._wake_executor()  # the executor re-reads the node's entities

    @property
    def switched(self) -> dict[str, list[str]]:
        """Per lane, the robots whose subscriptions were switched to batches (for logs and tests)."""
        return {leaf: sorted(self.lanes[leaf].taken) for leaf in BRIDGE_TOPICS}

    def summary(self) -> str:
        """One line: batches sent, rows received, the robots each lane took from batches."""
        taken = "; ".join(f"{leaf} of {', '.join(robots)} from batches" for leaf, robots in self.switched.items()
                          if robots) or "no robot taken over (no peer bridge; batches for a bag recorder only)"
        return f"step bridge: {self.sent} batch(es) sent, {self.received} row(s) received; {taken}"

    def flush(self) -> int:
        """Publish the batches collected since the last call (one per lane with rows), then the messages held
        back meanwhile, in order; returns how many batches."""
        sent = 0
        for lane in self.lanes.values():
            if len(lane.rows):
                lane.publisher.publish(lane.rows.message())
                lane.rows.clear()
                sent += 1
        self.sent += sent
        held = self._held
        for _ in range(len(held)):  # what is held meanwhile (another thread) waits for the next round
            publish_dds, msg = held.popleft()
            publish_dds(msg)
        return sent

    def drop(self, owner: Any) -> None:
        """Forget ``owner``'s taps and feeds (a node that failed or stops) and give its subscriptions back."""
        for lane in self.lanes.values():
            lane.taps = [t for t in lane.taps if t[0] is not owner]
            lane.records = [t for t in lane.records if t[0] is not owner]
            for robot, feed in list(lane.feeds.items()):
                mine = [i for i, entry in enumerate(feed.subs) if entry[0] is owner]
                for i in reversed(mine):
                    _, node, sub = feed.subs.pop(i)
                    sub.callback = feed.callbacks.pop(i)
                    if sub not in node._subscriptions:
                        node._subscriptions.append(sub)
                if not feed.subs:
                    del lane.feeds[robot]

    def release(self) -> None:
        """Give every switched subscription back to its node (before the nodes are destroyed)."""
        for owner in {entry[0] for lane in self.lanes.values() for f in lane.feeds.values() for entry in f.subs}:
            self.drop(owner)
