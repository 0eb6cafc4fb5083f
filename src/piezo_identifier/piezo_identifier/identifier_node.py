# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_identifier identifier`: Database -> A_i, b_i -> window of N_t -> QP -> Weights.

Weights are state: published reliable + transient_local with depth 1, so a compensator
that starts (or restarts) late receives the current model at once. A database that
cannot be used, or a solve that fails, publishes no weights; the reason goes to the log
and /diagnostics, and the next good database recovers (the stream logic is
:class:`piezo_hysteresis.runtime.identifier_streams.IdentifierStreams`).
"""
from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray

from piezo_hysteresis import ModelError, RecursiveIdentifier, warm_up
from piezo_hysteresis.runtime.identifier_streams import IdentifierStreams
from piezo_hysteresis.runtime.parameters import structure_from
from piezo_identifier.parameters import SPECS
from piezo_msgs.msg import Database, Weights
from piezo_ros import qos
from piezo_ros.lifecycle import ManagedNode
from piezo_ros.messages import database_from_msg, result_to_weights_msg
from piezo_ros.node_support import (
    OK,
    WARN,
    KeyedLog,
    accept_live_parameters,
    axis_topics,
    declare,
    publish_diagnostics,
    run_node,
    status,
)
from piezo_ros.peers import Peers, ReadyAnnouncer


class IdentifierNode(ManagedNode):
    HOLDS = "databases are not identified (the weights in effect stay)"

    def __init__(self, **node_options):
        super().__init__("identifier", **node_options)

    def configure(self) -> None:
        warm_up()                       # compile the kernels before subscribing: the first data must not wait
        p = declare(self, SPECS)
        self.axis, self.frame_id = p["axis"], p["frame_id"]
        self.structure = structure_from(p)
        self.core = RecursiveIdentifier.from_params(self.structure, p)
        accept_live_parameters(self, SPECS, self._retune)
        self.streams = IdentifierStreams.from_params(self.core, p, f"identifier node, axis {self.axis}", KeyedLog(self))
        self.inactive_databases = 0      # databases that came while deactivated: not identified
        topic = axis_topics(self, self.axis)
        peers = Peers(self)
        self.weights_pub = self.create_publisher(Weights, topic("weights"), qos.latched(),
                                                 event_callbacks=peers.publisher_events())
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(Database, topic("database"), self.on_database, qos.stream(qos.DATABASE_DEPTH),
                                 event_callbacks=peers.subscription_events())
        self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(f"axis {self.axis}: N_t = {self.core.window_size}, "
                               f"{self.structure.n_parameters} parameters, ProxQP warm-started")
        self.readiness = ReadyAnnouncer(self, p["ready_when"], peers)

    def _retune(self, changes: dict) -> str | None:
        """ros2 param set: new identifier options from the next database on."""
        try:
            self.core.retune(**changes)
        except ModelError as exc:
            return str(exc)
        return None

    def on_database(self, msg: Database) -> None:
        if not self.active:
            self.inactive_databases += 1
            return
        result = self.streams.database(msg.database_index, lambda: database_from_msg(msg, self.structure),
                                       msg.sample_time)
        if result is None:
            return                      # a replay, a database refused, a failed solve: the weights in effect stay
        out = result_to_weights_msg(result, self.structure, Weights(), self.axis)
        out.database_index = int(msg.database_index)
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = self.frame_id
        self.weights_pub.publish(out)

    def destroy_node(self):
        if self._configured:
            self.streams.save()
        return super().destroy_node()

    def publish_diagnostics(self) -> None:
        r = self.streams.last_result
        message = ("waiting for the first database" if r is None else
                   f"last solve: {r.status}" + ("" if r.ok else f" ({r.message})"))
        values = {**self.streams.counters(), "inactive_databases": self.inactive_databases,
                  "lifecycle_state": self.lifecycle_state}
        publish_diagnostics(self, self.diagnostics_pub, [status(
            f"piezo_identifier: axis {self.axis}", self.frame_id, OK if self.streams.healthy else WARN, message,
            values)])


def main(args=None):
    return run_node(IdentifierNode, "identifier", args)


if __name__ == "__main__":
    sys.exit(main())
