# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_recorder recorder`: record topics to a rosbag2 (mcap) through `rosbags`.

rosbag2 is not installable from PyPI, so this node subscribes with ``raw=True`` and writes
the CDR bytes it receives unchanged. The bag is readable by ``ros2 bag info`` and
PlotJuggler. SIGINT and SIGTERM close it cleanly: the node first drains what is still
arriving (until ``drain_time`` passes with no message other than /diagnostics), then writes
the metadata.

A SIGKILL gives no chance to close: rosbags' writers keep the mcap summary and the sqlite
transaction open until close, so an unclosed bag is not readable. With ``split_seconds``
> 0 the recording is a directory of bags ``part_000``, ``part_001``, ... each closed after
that many seconds, so a SIGKILL loses at most the part being written
(:func:`piezo_recordings.bag.bag_paths` lists the readable parts).
"""
from __future__ import annotations

import importlib
import pathlib
import signal
import sys
import time
from collections import Counter

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.parameters import READY_WHEN, Spec
from piezo_ros import qos
from piezo_ros.node_support import OK, ReadyAnnouncer, declare, make_executor, publish_diagnostics, status

from piezo_recordings.bag import typestore

DEFAULT_TOPICS = [
    "x/desired:piezo_msgs/msg/SampleChunk", "x/command:piezo_msgs/msg/SampleChunk",
    "x/measured:piezo_msgs/msg/SampleChunk", "x/database:piezo_msgs/msg/Database",
    "x/weights:piezo_msgs/msg/Weights", "/diagnostics:diagnostic_msgs/msg/DiagnosticArray",
]
LATCHED_TYPES = {"piezo_msgs/msg/Weights"}
#: Types the loop publishes transient_local (piezo_ros.qos); others are recorded volatile.
DURABLE_TYPES = {"piezo_msgs/msg/SampleChunk", "piezo_msgs/msg/Database", *LATCHED_TYPES}

SPECS = (
    READY_WHEN,
    Spec("output", "", "Bag directory to create (must not exist)"),
    Spec("topics", DEFAULT_TOPICS, "Topics to record as 'topic:package/msg/Type[:volatile|:transient_local]'"),
    Spec("storage", "mcap", "Storage plugin", choices=("mcap", "sqlite3")),
    Spec("stop_on_final", [], "Stop once a SampleChunk with final=true has arrived on each of these topics (one per "
         "axis; [] = never)"),
    Spec("drain_time", 0.5, "Quiet time (no message but /diagnostics) that ends the drain after a stop request [s]",
         0.0, 60.0),
    Spec("split_seconds", 0.0, "Close the bag and start the next part after this long (0 = one bag); "
         "closed parts survive a SIGKILL [s]", 0.0, 86400.0),
)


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
        self.writer, self.connections = None, {}
        self._open_part()
        self.awaiting_final = {self.resolve_topic_name(t) for t in p["stop_on_final"]}
        unknown = self.awaiting_final - {self.resolve_topic_name(t) for t, _, _ in self.topics}
        if unknown:
            raise ModelError(f"stop_on_final names topics that are not recorded: {sorted(unknown)}")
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
                                     raw=True)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._last_counts = Counter()
        self.create_timer(1.0, self.publish_diagnostics)
        if self.split_seconds > 0:
            self.create_timer(self.split_seconds, self._split)
        self.get_logger().info(f"recording {len(self.topics)} topics to {self.path} ({p['storage']}"
                               + (f", a new part every {self.split_seconds:g} s)" if self.split_seconds > 0 else ")"))
        self.readiness = ReadyAnnouncer(self, p["ready_when"])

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

    def close(self) -> None:
        self.writer.close()
        summary = ", ".join(f"{topic} {n}" for topic, n in sorted(self.counts.items()))
        self.get_logger().info(f"bag {self.path} closed: {sum(self.counts.values())} messages ({summary})")


def main(args=None):
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    stop = {"signal": None}

    def request_stop(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        # One executor for the node's life: rclpy.spin_once(node) adds and removes the node (and
        # rebuilds its wait set) at every wake-up, and the recorder wakes for every message.
        executor = make_executor()
        node = RecorderNode()
        executor.add_node(node)
        while stop["signal"] is None and not node.stop_requested:
            executor.spin_once(timeout_sec=0.05)
        # Drain: take what is already on its way before closing.
        node.last_message = time.monotonic()
        deadline = time.monotonic() + 30.0
        while time.monotonic() - node.last_message < node.drain_time and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
    except ModelError as exc:
        print(f"recorder: {exc}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
