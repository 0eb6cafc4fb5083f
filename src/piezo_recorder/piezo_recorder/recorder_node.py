# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_recorder recorder`: record topics to a rosbag2 (mcap) through `rosbags`.

rosbag2 is not installable from PyPI, so this node subscribes with ``raw=True`` and writes
the CDR bytes it receives unchanged. The bag is readable by ``ros2 bag info`` and
PlotJuggler. SIGINT and SIGTERM close it cleanly (``run_node``: the signal only asks to
stop): the node first drains what is still arriving (until ``drain_time`` passes with no
message other than /diagnostics), then writes the metadata.

A SIGKILL gives no chance to close: rosbags' writers keep the mcap summary and the sqlite
transaction open until close, so an unclosed bag is not readable. With ``split_seconds``
> 0 the recording is a directory of bags ``part_000``, ``part_001``, ... each closed after
that many seconds, so a SIGKILL loses at most the part being written
(:func:`piezo_recordings.bag.bag_paths` lists the readable parts).
"""
from __future__ import annotations

import importlib
import pathlib
import sys
import time
from collections import Counter

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer

from piezo_hysteresis import ModelError
from piezo_recorder.parameters import SPECS
from piezo_recordings.bag import typestore
from piezo_ros import qos
from piezo_ros.node_support import OK, declare, publish_diagnostics, run_node, spin_once, status
from piezo_ros.peers import Peers, ReadyAnnouncer

LATCHED_TYPES = {"piezo_msgs/msg/Weights"}
#: Types the loop publishes transient_local (piezo_ros.qos); others are recorded volatile.
DURABLE_TYPES = {"piezo_msgs/msg/SampleChunk", "piezo_msgs/msg/Database", *LATCHED_TYPES}


def _message_class(msgtype: str):
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _bag_qos(depth: int, durable: bool) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL if durable else QosDurability.VOLATILE,
               deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)


class RecorderNode(Node):
    def __init__(self, **node_options):
        super().__init__("recorder", **node_options)
        p = declare(self, SPECS)
        if not p["output"]:
            raise ModelError("parameter output (the bag directory) is required")
        self.path = pathlib.Path(p["output"])
        if self.path.exists():
            raise ModelError(f"bag {self.path} exists already; not overwriting")
        self.drain_time = p["drain_time"]
        self.split_seconds = p["split_seconds"]
        self.storage = StoragePlugin.MCAP if p["storage"] == "mcap" else StoragePlugin.SQLITE3
        self.stop_requested = False
        self.counts = Counter()
        self.parts_closed = 0
        self.last_message = time.monotonic()
        self.store = typestore()
        self.topics = [self._parse_topic(item) for item in p["topics"]]
        self.awaiting_final = {self.resolve_topic_name(t) for t in p["stop_on_final"]}
        unknown = self.awaiting_final - {self.resolve_topic_name(t) for t, _, _ in self.topics}
        if unknown:
            raise ModelError(f"stop_on_final names topics that are not recorded: {sorted(unknown)}")
        self.writer, self.connections = None, {}
        self._open_part()                # (every parameter checked first: a refused start leaves no bag)
        peers = Peers(self)
        for topic, msgtype, durable in self.topics:
            depth = 1 if msgtype in LATCHED_TYPES else qos.STREAM_DEPTH
            profile = qos.stream(depth) if durable else QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)
            msg_class = _message_class(msgtype)
            watch_final = msg_class if self.resolve_topic_name(topic) in self.awaiting_final else None
            # /diagnostics comes at 1 Hz from every node whatever the loop does: it does not
            # keep the drain open (it would rarely leave drain_time of quiet).
            periodic = msgtype == "diagnostic_msgs/msg/DiagnosticArray"
            self.create_subscription(msg_class, topic, self._make_callback(topic, watch_final, periodic), profile,
                                     raw=True, event_callbacks=peers.subscription_events())
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._last_counts = Counter()
        self.create_timer(1.0, self.publish_diagnostics)
        if self.split_seconds > 0:
            self.create_timer(self.split_seconds, self._split)
        self.get_logger().info(f"recording {len(self.topics)} topics to {self.path} ({p['storage']}"
                               + (f", a new part every {self.split_seconds:g} s)" if self.split_seconds > 0 else ")"))
        self.readiness = ReadyAnnouncer(self, p["ready_when"], peers)

    def _open_part(self) -> None:
        """Open the bag (or, when splitting, the next part) and register every topic in it."""
        path = self.path / f"part_{self.parts_closed:03d}" if self.split_seconds > 0 else self.path
        if self.split_seconds > 0:
            self.path.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(path, version=9, storage_plugin=self.storage)
        self.writer.open()
        self.connections = {}
        for topic, msgtype, durable in self.topics:
            depth = 1 if msgtype in LATCHED_TYPES else qos.STREAM_DEPTH
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=self.store, offered_qos_profiles=[_bag_qos(depth, durable)])

    def _split(self) -> None:
        self.writer.close()
        self.parts_closed += 1
        self._open_part()

    def publish_diagnostics(self) -> None:
        rates = {t: self.counts[t] - self._last_counts[t] for t, _, _ in self.topics}
        self._last_counts = Counter(self.counts)
        values = {"bag": str(self.path), "messages": sum(self.counts.values()), "parts_closed": self.parts_closed}
        values.update({f"{t} messages": self.counts[t] for t, _, _ in self.topics})
        values.update({f"{t} rate [1/s]": r for t, r in rates.items()})
        publish_diagnostics(self, self.diagnostics_pub,
                            [status("piezo_recorder: recorder", "", OK, "recording", values)])

    def _parse_topic(self, item: str):
        """'topic:pkg/msg/Type[:durability]' -> (resolved topic, type, durable).

        A transient_local reader does not match a volatile writer, so the durability must
        be the publisher's: by default transient_local for the loop's own stream types
        (piezo_ros.qos), volatile for everything else.
        """
        topic, _, rest = item.partition(":")
        msgtype, _, durability = rest.partition(":")
        if not topic or msgtype.count("/") != 2 or durability not in ("", "volatile", "transient_local"):
            raise ModelError(f"topics entry {item!r} must be 'topic:package/msg/Type[:volatile|:transient_local]'")
        durable = msgtype in DURABLE_TYPES if not durability else durability == "transient_local"
        return self.resolve_topic_name(topic), msgtype, durable

    def _make_callback(self, topic, watch_final, periodic=False):
        def callback(raw: bytes) -> None:
            now = self.get_clock().now().nanoseconds
            self.writer.write(self.connections[topic], now, raw)
            self.counts[topic] += 1
            if not periodic:
                self.last_message = time.monotonic()
            if watch_final is not None and topic in self.awaiting_final and deserialize_message(raw, watch_final).final:
                self.awaiting_final.discard(topic)
                if self.awaiting_final:
                    waiting = ", ".join(sorted(self.awaiting_final))
                    self.get_logger().info(f"final chunk on {topic}; waiting for {waiting}")
                else:
                    self.get_logger().info(f"final chunk on {topic}: stopping after the drain")
                    self.stop_requested = True
        return callback

    def drain(self, executor, longest: float) -> None:
        """Take what is already on its way (until ``drain_time`` of quiet, at most ``longest`` s)."""
        self.last_message = time.monotonic()
        deadline = time.monotonic() + longest
        while rclpy.ok() and time.monotonic() - self.last_message < self.drain_time and time.monotonic() < deadline:
            spin_once(executor, 0.02)

    def destroy_node(self):
        """Close the bag (its metadata written: readable), then the node."""
        if getattr(self, "writer", None) is not None:
            self.writer.close()
            summary = ", ".join(f"{topic} {n}" for topic, n in sorted(self.counts.items()))
            self.get_logger().info(f"bag {self.path} closed: {sum(self.counts.values())} messages ({summary})")
            self.writer = None
        return super().destroy_node()


#: The longest drain after the last final chunk, and after a stop signal [s]: on Ctrl-C the
#: other nodes stop too (nothing more is coming), and ros2 launch escalates to SIGTERM after 5 s.
#: (2 s of drain with 0.5 s of quiet lost all 300 chunks published right before the signal once
#: in four runs beside a second clone's make test: none had arrived within the 0.5 s.)
DRAIN_AFTER_FINAL_S = 30.0
DRAIN_AFTER_SIGNAL_S = 3.0


def _record(node: RecorderNode, executor, stopping) -> None:
    """Record until a signal or the last final chunk, then drain before the bag is closed."""
    while not stopping() and not node.stop_requested:
        spin_once(executor, 0.05)
    node.drain(executor, DRAIN_AFTER_SIGNAL_S if stopping() else DRAIN_AFTER_FINAL_S)


def main(args=None):
    return run_node(RecorderNode, "recorder", args, spin=_record)


if __name__ == "__main__":
    sys.exit(main())
