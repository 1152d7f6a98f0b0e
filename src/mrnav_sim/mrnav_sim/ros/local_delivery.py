"""In-process hand-off of per-step messages between the nodes of one container (ROS adapter).

rclpy (Jazzy) has no intra-process communication: a message between two nodes of one process is
converted to C and serialised by the publisher, passed through Fast DDS, and taken and rebuilt as
new Python objects by the subscriber, each side tens of microseconds. In lockstep that is paid for
every robot's odometry and command in every step, and with 100 robots it, not the MERNN
(11 us), set the round trip.

:class:`LocalDelivery` wires, once every node of a container is built, each *volatile* topic that a
node of the container publishes and another node of the container subscribes (in the mrnav graph:
``/<robot>/odom`` from the simulator to the robot's controller, ``/<robot>/wheel_cmd`` back):

- the subscription stays on the graph (DDS still matches it, so ``ros2 topic info``, the
  simulator's start check and discovery see the same graph) but it is taken off the executor: its
  callback is called with the publisher's own message object instead. The calls are queued and run
  from the container's loop (:meth:`LocalDelivery.deliver`), so that the lockstep chain
  simulator -> controller -> simulator does not recurse;
- the publisher still publishes through DDS, but only while some subscription other than the wired
  ones is matched (the launcher's recorder, a controller on another host, ``ros2 topic echo``; the
  count is refreshed every :data:`~mrnav_sim.ros.subscriber_count.DEFAULT_PERIOD_S` of wall time).

Latched (transient local) topics keep plain DDS delivery: a late joiner needs the stored sample.
A message object handed over must not be changed by its publisher before the subscribers ran: the
simulator refills a robot's odometry only after every command of the step is in, and every
controller builds a new command per step.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any, Iterable

from rclpy.qos import DurabilityPolicy

from mrnav_sim.ros.subscriber_count import SubscriberCount


@dataclass
class Route:
    """One wired topic: the publishers in the container and the subscriptions taken off the executor."""

    topic: str
    callbacks: list = field(default_factory=list)    # the wired subscriptions' callbacks, in wiring order
    hidden: list = field(default_factory=list)       # (owner, Node, Subscription) taken off the executor
    publishers: list = field(default_factory=list)   # (owner, Publisher) whose publish() was replaced


def _volatile(entity) -> bool:
    return entity.qos_profile.durability == DurabilityPolicy.VOLATILE


class LocalDelivery:
    """The wired topics of one container and the queue of callbacks still to run (see the module docstring)."""

    def __init__(self) -> None:
        self.routes: dict[str, Route] = {}
        self._queue: deque = deque()

    def wire(self, nodes: Iterable[tuple[Any, Any]]) -> list[str]:
        """Wire the volatile topics published and subscribed among ``nodes`` ((owner, rclpy Node) pairs).

        Call it after every node is built and before any is added to an executor. ``owner`` is what
        :meth:`drop` is later called with (the container's member). Returns the wired topic names.
        """
        nodes = list(nodes)
        pubs: dict[str, list] = {}
        for owner, node in nodes:
            for pub in node.publishers:
                if _volatile(pub):
                    pubs.setdefault(pub.topic_name, []).append((owner, pub))
        for owner, node in nodes:
            for sub in list(node.subscriptions):
                topic = sub.topic_name
                if sub.raw or not _volatile(sub) or topic not in pubs:
                    continue
                if any(pub.msg_type is not sub.msg_type for _, pub in pubs[topic]):
                    continue
                route = self.routes.setdefault(topic, Route(topic))
                route.callbacks.append(sub.callback)
                route.hidden.append((owner, node, sub))
                node._subscriptions.remove(sub)  # off the executor; given back to the node by release()
        for topic, route in self.routes.items():
            for owner, pub in pubs[topic]:
                route.publishers.append((owner, pub))
                self._replace_publish(pub, route)
        return sorted(self.routes)

    def _replace_publish(self, pub, route: Route) -> None:
        publish_dds = pub.publish
        queue = self._queue
        matched = SubscriberCount(pub)  # asked per message, so cached (see mrnav_sim.ros.subscriber_count)

        def publish(msg) -> None:
            if isinstance(msg, bytes):  # serialised: for DDS only
                publish_dds(msg)
                return
            for callback in route.callbacks:
                queue.append((callback, msg))
            if matched.count() > len(route.hidden):
                publish_dds(msg)

        pub.publish = publish

    @property
    def pending(self) -> int:
        """How many callbacks are queued."""
        return len(self._queue)

    def deliver(self) -> int:
        """Run the callbacks queued so far, in order (not those they queue in turn); returns how many ran."""
        n = len(self._queue)
        for _ in range(n):
            callback, msg = self._queue.popleft()
            callback(msg)
        return n

    def drop(self, owner: Any) -> None:
        """Unwire ``owner``'s subscriptions (a node that failed or stops) and give them back to its node."""
        for route in self.routes.values():
            for entry in [e for e in route.hidden if e[0] is owner]:
                route.hidden.remove(entry)
                route.callbacks.remove(entry[2].callback)
                self._give_back(entry[1], entry[2])
        kept = [(cb, msg) for cb, msg in self._queue if any(cb in r.callbacks for r in self.routes.values())]
        self._queue.clear()  # in place: the publishers hold this deque
        self._queue.extend(kept)

    def release(self) -> None:
        """Give every hidden subscription back to its node (before the nodes are destroyed)."""
        for route in self.routes.values():
            for _, node, sub in route.hidden:
                self._give_back(node, sub)
            route.hidden, route.callbacks = [], []
        self._queue.clear()

    @staticmethod
    def _give_back(node, sub) -> None:
        if sub not in node._subscriptions:
            node._subscriptions.append(sub)

