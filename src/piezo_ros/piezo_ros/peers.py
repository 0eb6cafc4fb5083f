# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
""""My peers are listening": one definition, re-checked on matched events (:class:`Peers`).

The readiness handshake (:class:`ReadyAnnouncer`) and the compensator's start gate both ask
it. An endpoint of this node is *listening* when DDS has matched it with every peer the ROS
graph knows on the other side of its topic (and at least the number asked for): the graph
learns of a reader as soon as discovery does, the match follows, and a sample written in
between is not reliably delivered to it (late-joiner history, eProsima/Fast-DDS#3822).

Endpoints created with :meth:`Peers.publisher_events` / :meth:`Peers.subscription_events`
report each new match, and whoever waits is asked again at once. Matches are not the only
change (a reader the graph knew may leave without ever matching), so a slow timer asks
again too.
"""
from __future__ import annotations

from piezo_hysteresis._checks import ModelError

#: Latched topic on which each loop node announces, once, that its endpoints are matched.
READY_TOPIC = "/loop_ready"


def parse_waits(items, what: str) -> list[tuple[str, int]]:
    """``['topic:n', ...]`` as ``[(topic, n), ...]``; a clear error for anything else."""
    waits = []
    for item in items:
        topic, _, count = str(item).rpartition(":")
        if not topic or not count.isdigit():
            raise ModelError(f"{what} entry {item!r} must be 'topic:count'")
        waits.append((topic, int(count)))
    return waits


def _peers(node, endpoint) -> tuple[int, int]:
    """(peers DDS matched to ``endpoint``, peers the graph knows on the other side of its topic)."""
    if hasattr(endpoint, "get_subscription_count"):          # a publisher: its readers
        return endpoint.get_subscription_count(), node.count_subscribers(endpoint.topic_name)
    return endpoint.get_publisher_count(), node.count_publishers(endpoint.topic_name)


def listening(node, endpoints, at_least: int = 1) -> bool:
    """Whether ``endpoints`` (this node's own on one topic) listen: together at least
    ``at_least`` peers matched, and each matched to every peer the graph knows for it.
    """
    if not endpoints:
        return False
    matched = 0
    for endpoint in endpoints:
        have, known = _peers(node, endpoint)
        if have < known:
            return False
        matched += have
    return matched >= at_least


def own_endpoints(node, topic: str) -> list:
    """This node's publishers and subscriptions on ``topic`` (relative names resolved as ROS does)."""
    name = topic if topic.startswith("/") else node.resolve_topic_name(topic)
    return [p for p in node.publishers if p.topic_name == name] + \
        [s for s in node.subscriptions if s.topic_name == name]


def matched_peers(node, topic: str) -> int | None:
    """Peers matched to this node's own endpoints on ``topic``; None if it has none there."""
    endpoints = own_endpoints(node, topic)
    return sum(_peers(node, e)[0] for e in endpoints) if endpoints else None


class Peers:
    """One node's matched events, and who waits on them.

    ``on_change(callback)`` registers ``callback()`` to run after every match (and every
    ``recheck`` seconds); pass ``publisher_events()`` / ``subscription_events()`` as the
    ``event_callbacks`` of the endpoints whose matches matter.
    """

    def __init__(self, node, recheck: float = 1.0):
        self.node = node
        self._callbacks: list = []
        self._recheck = node.create_timer(recheck, self._changed)

    def on_change(self, callback) -> None:
        self._callbacks.append(callback)

    def publisher_events(self, on_match=None):
        """Event callbacks for a publisher; ``on_match(info)`` is called at each of its own matches too."""
        from rclpy.event_handler import PublisherEventCallbacks
        return PublisherEventCallbacks(matched=lambda info: self._matched(info, on_match))

    def subscription_events(self, on_match=None):
        """Event callbacks for a subscription; ``on_match(info)`` as for a publisher."""
        from rclpy.event_handler import SubscriptionEventCallbacks
        return SubscriptionEventCallbacks(matched=lambda info: self._matched(info, on_match))

    def _matched(self, info, on_match) -> None:
        if on_match is not None:
            on_match(info)
        self._changed()

    def listening(self, endpoints, at_least: int = 1) -> bool:
        return listening(self.node, endpoints, at_least)

    def _changed(self) -> None:
        for callback in list(self._callbacks):
            callback()


class ReadyAnnouncer:
    """The loop's readiness handshake, one node's half: once every ``topic:n`` of
    ``ready_when`` listens (:func:`listening` with at least n peers), the node's name is
    published on the latched :data:`READY_TOPIC`. The planner starts only after it has
    heard every node it is told to wait for, so no sample is sent before every reader is
    matched to its writer in both directions -- by the matches themselves, not by a fixed
    delay. An empty ``ready_when`` announces at once.

    The announcement is repeated every ``repeat`` seconds: a reader that matched the
    writer after the first one is not reliably handed the latched history by Fast DDS
    (eProsima/Fast-DDS#3822), and one loop run here waited forever for it.
    """

    def __init__(self, node, ready_when, peers: Peers | None = None, repeat: float = 1.0):
        from std_msgs.msg import String

        from piezo_ros import qos
        self.node = node
        self.waits = parse_waits(ready_when, "ready_when")
        missing = [t for t, _ in self.waits if not own_endpoints(node, t)]
        if missing:
            raise ModelError(f"ready_when names topics this node has no endpoint on: {missing}")
        self._message = String(data=node.get_fully_qualified_name())
        self.publisher = node.create_publisher(String, READY_TOPIC, qos.latched())
        self.ready = False
        self._repeat = repeat
        self._repeater = None
        self.peers = peers or Peers(node)
        self.peers.on_change(self.check)
        self.check()

    def pending(self) -> list[str]:
        """The ``topic:n`` entries not met yet, with what is matched now."""
        return [f"{t}:{n} (matched {matched_peers(self.node, t)})" for t, n in self.waits
                if not listening(self.node, own_endpoints(self.node, t), n)]

    def check(self) -> bool:
        if not self.ready and not self.pending():
            self.ready = True
            self.publisher.publish(self._message)
            self._repeater = self.node.create_timer(self._repeat, lambda: self.publisher.publish(self._message))
            self.node.get_logger().info(f"ready: {', '.join(f'{t}>={n}' for t, n in self.waits) or 'no waits'}")
        return self.ready
