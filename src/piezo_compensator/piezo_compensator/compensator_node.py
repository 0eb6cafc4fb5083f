# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_compensator compensator`: x = Γ⁻¹[y_d] per sample, databases of (x, y), weight swaps.

Data-driven: every desired chunk is answered at once with a command chunk carrying the
same sample indices, so the loop runs at whatever pace the planner sets. Measured
chunks are paired with the commands sent for the same indices and cut into databases.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from piezo_compensator.parameters import SPECS
from piezo_hysteresis import ModelError, warm_up
from piezo_hysteresis.runtime.compensator import FROM_FILE, FeedforwardCompensator
from piezo_hysteresis.runtime.compensator_streams import CompensatorStreams
from piezo_hysteresis.runtime.handover import Handover, HandoverWriter, Takeover, read_handover
from piezo_hysteresis.runtime.learning import LineLearning
from piezo_hysteresis.runtime.parameters import structure_from
from piezo_hysteresis.runtime.preview import PreviewChain, read_dynamics
from piezo_hysteresis.runtime.weights_file import load_weights
from piezo_msgs.msg import Database, SampleChunk, Weights
from piezo_ros import qos
from piezo_ros.lifecycle import ManagedNode
from piezo_ros.messages import chunk_to_msg, chunk_values, database_to_msg, stamp_ns, weights_from_msg
from piezo_ros.peers import Peers, ReadyAnnouncer
from piezo_ros.node_support import (
    OK,
    WARN,
    KeyedLog,
    accept_live_parameters,
    axis_topics,
    compensator_status_name,
    declare,
    publish_diagnostics,
    run_node,
    status,
)

class CompensatorNode(ManagedNode):
    HOLDS = "desired samples are not commanded (the amplifier holds its input)"

    def __init__(self, **node_options):
        super().__init__("compensator", **node_options)

    def configure(self) -> None:
        warm_up()                       # compile the kernels before subscribing: the first data must not wait
        p = declare(self, SPECS)
        self.axis, self.sample_time, self.frame_id = p["axis"], p["sample_time"], p["frame_id"]
        self.structure = structure_from(p)
        self.core = FeedforwardCompensator.from_params(self.structure, p)
        accept_live_parameters(self, SPECS, self._retune)
        # Desired chunks stamped before this node started are replayed history (streams.queue).
        self.chain = None
        if p["dynamics_file"]:
            dynamics = read_dynamics(p["dynamics_file"], self.sample_time)
            if not dynamics.empty:
                self.chain = PreviewChain(dynamics, (p["x_min"], p["x_max"]), p["slew_rate"], p["rest_input"])
            self.get_logger().info(f"dynamics from {p['dynamics_file']}: {dynamics.describe()}; the desired chunks "
                                   f"must carry {dynamics.preview} samples of preview (the planner's preview_samples)")
        self.learning = None
        if p["learning_period"]:
            self.learning = LineLearning(p["learning_period"], p["learning_gain"],
                                         p["learning_cutoff"] / self.sample_time, self.sample_time,
                                         p["learning_lead"], start=3 * self.core.database_size)
            self.get_logger().info(f"learning across periods of {p['learning_period']} samples (gain "
                                   f"{p['learning_gain']:g}) from sample {self.learning.start} on")
        self.streams = CompensatorStreams.from_params(self.core, p, self.get_clock().now().nanoseconds,
                                                      KeyedLog(self), self.chain, self.learning)
        self.inactive_desired = 0       # desired chunks that came while deactivated: not commanded
        self._topic = topic = axis_topics(self, self.axis)
        # Each new match may be the one the first command waits for (release_desired).
        self.peers = Peers(self)
        self.peers.on_change(self.release_desired)
        self.command_pub = self.create_publisher(SampleChunk, topic("command"), qos.stream(),
                                                 event_callbacks=self.peers.publisher_events())
        self.database_pub = self.create_publisher(Database, topic("database"), qos.stream(qos.DATABASE_DEPTH),
                                                  event_callbacks=self.peers.publisher_events())
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        for msg_type, name, callback, profile in ((SampleChunk, "desired", self.on_desired, qos.stream()),
                                                  (SampleChunk, "measured", self.on_measured, qos.stream()),
                                                  (Weights, "weights", self.on_weights, qos.latched())):
            self.create_subscription(msg_type, topic(name), callback, profile,
                                     event_callbacks=self.peers.subscription_events())
        self.create_timer(1.0, self.publish_diagnostics)
        if self.streams.queue.wait_s > 0:
            self.create_timer(0.02, self.release_desired)     # a wait for weights that times out
        self.handover = None
        self.takeover: Takeover | None = None     # a predecessor's record, until the stage says where it stopped
        # The input the stage's amplifier holds: where a predecessor stopped (a restart of this
        # node), or samples it held through instead of our commands (a restart of the stage).
        self.create_subscription(SampleChunk, topic("held_input"), self.on_held_input, qos.latched())
        if p["handover_file"]:
            self._take_over(p["handover_file"], p["handover_max_age"], p["handover_wait"])
        if p["initial_weights"] and (self.takeover is None or self.takeover.found.weights is None):
            self._load_initial_weights(p["initial_weights"])
        self.get_logger().info(
            f"axis {self.axis}: N_k = {self.core.database_size}, x in [{p['x_min']}, {p['x_max']}] V, "
            f"{self.structure.n_parameters} model parameters; "
            + ("compensating from the first sample" if self.core.compensating else
               f"uncompensated (nominal gain {p['nominal_gain']:.4g}) until the first weights"))
        self.readiness = ReadyAnnouncer(self, p["ready_when"], self.peers)

    def _retune(self, changes: dict) -> str | None:
        """ros2 param set slew_rate: the limit applies from the next command on."""
        try:
            self.core.set_slew_rate(changes["slew_rate"])
        except ModelError as exc:
            return str(exc)
        if self.chain is not None:
            self.chain.max_step = float(changes["slew_rate"]) * self.sample_time
        self.get_logger().info(f"slew_rate {changes['slew_rate']:g} V/s from sample {self.core.next_sample_index} on")
        return None

    def _load_initial_weights(self, path: str) -> None:
        """Compensate from the first sample with the weights of a file (a parameter error if unusable)."""
        weights, meta = load_weights(path)
        reason = self.core.offer_weights(weights, database=FROM_FILE)
        if reason is not None:
            raise ModelError(f"initial_weights {path}: {reason}")
        self.get_logger().info(f"initial weights from {path} ({meta.get('source', 'no source recorded')})")

    def _take_over(self, path: str, max_age: float, wait: float) -> None:
        """Find a predecessor's handover record (if it died recently): resume once the stage says
        where it stopped, or after ``wait`` s (handover.Takeover).
        """
        self._handover_path = path
        found, why = read_handover(path, self.structure, self.axis, max_age)
        if found is None:
            self.get_logger().info(f"no handover: {why}")
        else:
            self.takeover = Takeover(found, wait, time.monotonic())
            self._deadline_timer = self.create_timer(wait, self._on_handover_deadline)
        try:
            self.handover = HandoverWriter(path, self.structure, self.axis)
        except OSError as exc:
            raise ModelError(f"handover_file {path!r} cannot be written: {exc}") from exc

    def on_held_input(self, msg: SampleChunk) -> None:
        if len(msg.values) != 1:
            return
        last_commanded, value = int(msg.first_sample_index), float(msg.values[0])
        if self.takeover is None:       # running: the stage held its input through our commands?
            self.streams.held_input(last_commanded, value)
            return
        choice = self.takeover.stage_reported(last_commanded, value)
        if choice is not None:
            self._resume(*choice)
            self.release_desired()

    def _resume(self, found: Handover, note: str, resend: bool = False) -> None:
        """Continue from ``found``: the stage holds its last command and has its operator state.

        ``resend``: the stage has not said where it stopped, so the record's last chunk may
        never have reached it; it is sent again (a repeat for a stage that had it).
        """
        self.takeover = None
        reason = self.streams.take_over(found)
        if resend and found.last_chunk is not None:
            now = self.get_clock().now()
            out = chunk_to_msg(SampleChunk(), self.axis, found.last_chunk_first, found.last_chunk, self.sample_time)
            out.header.stamp = now.to_msg()
            out.header.frame_id = self.frame_id
            self.streams.resent(found.last_chunk_first, found.last_chunk, now.nanoseconds)
            self.command_pub.publish(out)
        self.get_logger().warning(
            f"resuming from {self._handover_path} ({found.age_s:.1f} s old): the predecessor commanded samples up "
            f"to {found.next_sample_index - 1}; the amplifier holds {found.last_command:.4f} V; weights of "
            + (f"database {found.weights_database}" if found.weights is not None else "none (nominal gain)")
            + ("" if reason is None else f" refused: {reason}") + note)

    def destroy_node(self):
        if getattr(self, "handover", None) is not None:     # None too if never configured
            self.handover.close()       # ended cleanly: nothing for a successor to resume
        return super().destroy_node()

    # callbacks ----------------------------------------------------------------
    def on_desired(self, msg: SampleChunk) -> None:
        if not self.active:
            self.inactive_desired += 1
            return
        if not self.streams.queue.offer(int(msg.first_sample_index), len(msg.values), msg, stamp_ns(msg.header.stamp)):
            # Published before this node existed (history replayed to a restarted compensator):
            # the time of these samples has passed and the stage held its input through them.
            self.get_logger().info(f"desired {msg.first_sample_index}.. was published before this node started: "
                                   "not commanded", throttle_duration_sec=5.0)
            return
        self.release_desired()

    def _on_handover_deadline(self) -> None:
        self.destroy_timer(self._deadline_timer)
        self.release_desired()

    def release_desired(self) -> None:
        """Command what the queue lets go: once the start gate is open (the stage listens and a
        restart knows where to resume), every chunk not waiting for due weights.
        """
        queue = self.streams.queue
        if not self.active:
            return                      # deactivated: nothing is commanded (what waits, waits on)
        if not queue.opened:
            if not queue.items:
                return                  # nothing to command yet: the first chunk asks again
            if self.takeover is not None:
                choice = self.takeover.expired(time.monotonic())
                if choice is None:
                    return              # the stage's report of its held input decides where to resume
                self._resume(*choice, resend=True)
            if not self.peers.listening([self.command_pub]):
                return
            queue.open()
        for msg, timed_out in queue.release(time.monotonic()):
            if timed_out is not None:
                self.get_logger().warning(f"weights of database {timed_out} not in after {queue.wait_s:g} s: "
                                          "commanding on with the weights in effect", throttle_duration_sec=5.0)
            self._answer(msg)

    def _answer(self, msg: SampleChunk) -> None:
        now = self.get_clock().now()
        first = int(msg.first_sample_index)
        x = self.streams.command(first, chunk_values(msg), now.nanoseconds, np.asarray(msg.preview, dtype=float))
        if x is None:
            return                      # history replayed to a late-matched reader: already done
        out = chunk_to_msg(SampleChunk(), self.axis, first, x, self.sample_time, msg.final)
        out.header.stamp = now.to_msg()
        out.header.frame_id = self.frame_id
        if self.handover is not None:
            # Written before the chunk is published: a kill in between leaves the record one chunk
            # ahead of the stage (its previous slot then matches the stage's report), never behind.
            core = self.core
            # What the amplifier holds: with dynamics the command after their inverse, not the core's.
            last = self.chain.last_command if self.chain is not None else core.last_command
            self.handover.write(core.next_sample_index, last, core.peek_state(),
                                core.weights_in_effect, core.weights_database, x)
        self.command_pub.publish(out)

    def on_measured(self, msg: SampleChunk) -> None:
        databases = self.streams.measured(int(msg.first_sample_index), chunk_values(msg),
                                          stamp_ns(msg.header.stamp), time.monotonic())
        for database in databases:
            out = database_to_msg(database, Database(), self.axis, self.sample_time, self.structure.output_unit)
            out.header.stamp = self.get_clock().now().to_msg()
            out.header.frame_id = self.frame_id
            self.database_pub.publish(out)

    def on_weights(self, msg: Weights) -> None:
        weights, invalid = None, ""
        if msg.status != Weights.STATUS_GATED:
            try:
                weights = weights_from_msg(msg)
            except ModelError as exc:
                invalid = str(exc)
        self.streams.weights(msg.database_index, weights, gated=msg.status == Weights.STATUS_GATED,
                             invalid=invalid, window_size=msg.window_size)
        self.release_desired()

    def publish_diagnostics(self) -> None:
        problems = self.streams.problems()
        message = "; ".join(problems) or ("compensating" if self.core.compensating else "nominal gain")
        values = {**self.streams.counters(), "inactive_desired": self.inactive_desired,
                  "lifecycle_state": self.lifecycle_state}
        if self.learning is not None:
            rms = self.learning.rms_per_period
            values.update(learning_periods=self.learning.periods_learnt, learning_rms=f"{rms[-1]:.3g}" if rms else "",
                          learning_stopped=self.learning.stopped)
        if self.chain is not None:
            values.update(dynamics=self.chain.dynamics.describe(), short_preview_chunks=self.chain.short_preview,
                          clipped_after_dynamics=self.chain.clipped)
        publish_diagnostics(self, self.diagnostics_pub, [status(
            compensator_status_name(self.axis), self.frame_id, WARN if problems else OK, message, values)])


def main(args=None):
    return run_node(CompensatorNode, "compensator", args)


if __name__ == "__main__":
    sys.exit(main())
