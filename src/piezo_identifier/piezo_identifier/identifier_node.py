# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_identifier identifier`: Database -> A_i, b_i -> window of N_t -> QP -> Weights.

Weights are state: published reliable + transient_local with depth 1, so a compensator
that starts (or restarts) late receives the current model at once. A database that
cannot be used, or a solve that fails, publishes no weights; the reason goes to the log
and /diagnostics, and the next good database recovers.
"""
from __future__ import annotations

import os
import pathlib
import sys

from diagnostic_msgs.msg import DiagnosticArray

from piezo_hysteresis import ModelError, RecursiveIdentifier, warm_up
from piezo_hysteresis.identification.qp import GATED
from piezo_hysteresis.runtime.parameters import structure_from
from piezo_hysteresis.runtime.weights_file import save_weights
from piezo_identifier.parameters import SPECS
from piezo_msgs.msg import Database, Weights
from piezo_ros import qos
from piezo_ros.lifecycle import ManagedNode
from piezo_ros.messages import database_from_msg, result_to_weights_msg
from piezo_ros.node_support import (
    OK,
    WARN,
    ReadyAnnouncer,
    accept_live_parameters,
    axis_topics,
    declare,
    publish_diagnostics,
    run_node,
    status,
)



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
        self.weights_file, self.save_every = p["weights_file"], p["save_every"]
        if self.weights_file:
            folder = pathlib.Path(self.weights_file).resolve().parent
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ModelError(f"weights_file {self.weights_file!r}: {exc}") from exc
            if not os.access(folder, os.W_OK):
                raise ModelError(f"weights_file {self.weights_file!r}: {folder} is not writable")
        self._saved_database = None        # database index of the weights last written
        self.published = 0
        self.gated = 0
        self.failures = 0
        self.rejected_databases = 0
        self.inactive_databases = 0      # databases that came while deactivated: not identified
        self.last_result = None
        self.last_database = None
        self.last_problem = ""
        topic = axis_topics(self, self.axis)
        self.weights_pub = self.create_publisher(Weights, topic("weights"), qos.latched())
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(Database, topic("database"), self.on_database, qos.stream(qos.DATABASE_DEPTH))
        self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(f"axis {self.axis}: N_t = {self.core.window_size}, "
                               f"{self.structure.n_parameters} parameters, ProxQP warm-started")
        self.readiness = ReadyAnnouncer(self, p["ready_when"])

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
        if self.last_database is not None and msg.database_index <= self.last_database:
            return  # replayed history (transient_local) of a database already used
        self.last_database = int(msg.database_index)
        try:
            database = database_from_msg(msg, self.structure)
            if abs(msg.sample_time - self.structure.sample_time) > 1e-12 * self.structure.sample_time:
                raise ModelError(f"sample time {msg.sample_time} s differs from the model's "
                                 f"{self.structure.sample_time} s")
            result = self.core.add_database(database.x, database.y, database.first_sample_index,
                                            database.initial_state)
        except ModelError as exc:
            self.rejected_databases += 1
            self.last_problem = f"database {msg.database_index} rejected: {exc}"
            self.get_logger().warning(self.last_problem)
            return
        self.last_result = result
        gated = result.status == GATED
        if not result.ok and not gated:
            self.failures += 1
            self.last_problem = f"database {msg.database_index}: {result.status}: {result.message}"
            self.get_logger().warning(f"no new weights: {self.last_problem}")
            return
        out = result_to_weights_msg(result, self.structure, Weights(), self.axis)
        out.database_index = int(msg.database_index)
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = self.frame_id
        self.weights_pub.publish(out)
        if gated:      # published with status gated, so the decision is on the topic; weights in effect stay
            self.gated += 1
            self.get_logger().info(f"database {msg.database_index}: candidate {result.message}")
            return
        self.published += 1
        if self.weights_file and self.save_every and self.published % self.save_every == 0:
            self.save_weights()
        self.get_logger().info(f"database {msg.database_index}: weights published (window {result.window_size}, "
                               f"cost {result.cost:.3g} V^2, {result.iterations} iterations, "
                               f"{result.solve_time * 1e3:.2f} ms)"
                               + (f"; {result.message}" if result.message else ""))

    def save_weights(self) -> None:
        """Write the newest weights to ``weights_file`` (atomically; a failure is logged, not raised)."""
        w = self.core.weights_
        if not self.weights_file or w is None or self._saved_database == self.last_database:
            return
        try:
            save_weights(self.weights_file, w, {"source": f"identifier node, axis {self.axis}",
                                                "database_index": self.last_database,
                                                "window_size": self.last_result.window_size})
            self._saved_database = self.last_database
        except OSError as exc:
            self.get_logger().error(f"weights_file {self.weights_file}: {exc}")

    def destroy_node(self):
        if self._configured:
            self.save_weights()
        return super().destroy_node()

    def publish_diagnostics(self) -> None:
        r = self.last_result
        healthy = (r is None or r.ok or r.status == GATED) and not self.rejected_databases
        message = ("waiting for the first database" if r is None else
                   f"last solve: {r.status}" + ("" if r.ok else f" ({r.message})"))
        values = {
            "databases": self.core.n_databases_, "weights_published": self.published,
            "failed_solves": self.failures, "rejected_databases": self.rejected_databases,
            "inactive_databases": self.inactive_databases, "lifecycle_state": self.lifecycle_state,
            "last_problem": self.last_problem,
            "last_solve_time_ms": "" if r is None else f"{r.solve_time * 1e3:.3f}",
            "last_cost": "" if r is None else f"{r.cost:.6g}",
            "last_iterations": "" if r is None else r.iterations,
            "gated": self.gated, "last_gate": "" if r is None else r.gate.verdict,
            "last_gate_costs": "" if r is None else f"{r.gate.candidate_cost:.4g} / {r.gate.in_effect_cost:.4g}",
            "last_polished": "" if r is None else r.polished,
            "last_window_rank": "" if r is None else f"{r.window.rank}/{self.structure.n_parameters}",
            "last_excited_input": "" if r is None else f"{r.window.input_min:.4g} .. {r.window.input_max:.4g} V",
        }
        publish_diagnostics(self, self.diagnostics_pub, [status(
            f"piezo_identifier: axis {self.axis}", self.frame_id, OK if healthy else WARN, message, values)])


def main(args=None):
    return run_node(IdentifierNode, "identifier", args)


if __name__ == "__main__":
    sys.exit(main())
