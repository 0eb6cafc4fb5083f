# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_compensator compensator`: x = Γ⁻¹[y_d] per sample, databases of (x, y), weight swaps.

Data-driven: every desired chunk is answered at once with a command chunk carrying the
same sample indices, so the loop runs at whatever pace the planner sets. Measured
chunks are paired with the commands sent for the same indices and cut into databases.
"""
from __future__ import annotations

import collections
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from piezo_hysteresis import ModelError, warm_up
from piezo_hysteresis.runtime.command_history import FOREIGN, CommandHistory
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.runtime.handover import Handover, HandoverWriter, read_handover, record_for_stage
from piezo_hysteresis.runtime.parameters import AXIS, FRAME_ID, MODEL, READY_WHEN, SAMPLE_TIME, Spec, structure_from
from piezo_hysteresis.runtime.stage_holds import StageHolds
from piezo_hysteresis.runtime.weights_file import load_weights
from piezo_hysteresis.runtime.weights_wait import WeightsWait
from piezo_msgs.msg import Database, SampleChunk, Weights
from piezo_ros import qos
from piezo_ros.lifecycle import ManagedNode
from piezo_ros.messages import chunk_to_msg, chunk_values, database_to_msg, stamp_ns, weights_from_msg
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

SPECS = (
    AXIS, SAMPLE_TIME, FRAME_ID, READY_WHEN, *MODEL,
    Spec("nominal_gain", 4.0 / 3.0, "y per x before the first weights [V/V] (XYZ200M: 20 V sensor / 15 V input)",
         1e-6, 1e6),
    Spec("x_min", -7.5, "Lowest command: amplifier input range [V]", -1e3, 1e3),
    Spec("x_max", 7.5, "Highest command: amplifier input range [V]", -1e3, 1e3),
    Spec("rest_input", 0.0, "The amplifier input before the first command [V] (0: off; a unipolar stage held at "
         "its working point: the centre of its range), moved into [x_min, x_max]: the model starts relaxed there "
         "and the first command is slew-limited from it", -1e3, 1e3),
    Spec("slew_rate", 1000.0, "Largest rate of change of the command [V/s] (1 V per sample at 1 kHz; "
         "an assumption: set your amplifier's)", 1e-3, 1e9, live=True),
    Spec("database_size", 1000, "Samples N_k per database", 10, 10_000_000),
    Spec("slope_eps", 1e-3, "Required lower bound of incoming inverse-superposition slopes", 0.0, 1e3),
    Spec("weights_delay", 100, "New weights take effect this many samples after the end of their database "
         "(a fixed point of the sample stream, so runs are reproducible); -1 = on arrival", -1, 1_000_000),
    Spec("weights_wait", 0.0, "Hold the desired sample at which a database's weights are due until they have "
         "arrived, at most this long [s, wall time]; 0 = never hold (real time). With it a ROS run is the "
         "offline computation whatever the machine's speed (run_loop sets it for rate factors > 1)", 0.0, 60.0),
    Spec("measurement_timeout", 0.5, "Measurements missing longer than this [s, wall time] end the "
         "database being filled: no database mixes data from before and after a sensor silence (on a real "
         "stage the input is held and creep goes on meanwhile). 0 = off, for a stage whose time advances "
         "only with its commands (the simulated one): there the sample indices alone say what was lost", 0.0, 1e6),
    Spec("history_samples", 65536, "Commands kept for pairing with late measurements", 1024, 10_000_000),
    Spec("causality_tolerance", 0.5, "A measurement stamped more than this before the command this node sent "
         "for its samples answers another command (a predecessor's, replayed after a restart) and goes into no "
         "database [s]; allows for clock offsets between hosts", 0.0, 1e6),
    Spec("handover_file", "", "Restart handover record, rewritten after every command chunk (a memory-mapped "
         "file on local disk or tmpfs); a compensator started after its predecessor died resumes from it with "
         "the stage's hysteresis state. Empty: no handover"),
    Spec("handover_wait", 3.0, "After a restart, how long the first command waits for the stage's report of "
         "the input it holds (<axis>/held_input), which says whether the predecessor's last chunk reached it; "
         "after that the record is trusted as written [s, wall time]", 0.0, 60.0),
    Spec("handover_max_age", 10.0, "A record older than this is not resumed: the stage may have been "
         "restarted or moved since [s]", 0.0, 1e6),
    Spec("max_hold_simulated", 60_000, "Samples without a command are tracked as the amplifier holding its input, "
         "up to this many (creep has settled by then) [samples]", 1, 10_000_000),
    Spec("initial_weights", "", "Weights file (experiment recording, the identifier's weights_file, diagnose) to "
         "compensate with from the first sample; its model structure must equal this node's. Empty: nominal gain "
         "until the first identified weights"),
)

#: weights_label of weights loaded from a file (identified weights carry their database index >= 0).
FILE_WEIGHTS_LABEL = -2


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
        self.weights_delay = p["weights_delay"]
        self.wait = WeightsWait(p["weights_wait"], p["weights_delay"], p["database_size"])
        self.history = CommandHistory(p["history_samples"], int(p["causality_tolerance"] * 1e9))
        self._measured_end = None                 # sample after the last measurement recorded
        self.holds = StageHolds()                 # the stage held its input through our commands
        self.measurement_timeout = p["measurement_timeout"]
        self.last_measurement = None      # monotonic time of the last measured chunk
        self.sensor_silences = 0
        self.desired_gaps = 0
        self.repeated_chunks = 0
        self.rejected_measurements = 0
        self.databases_published = 0
        self.rejected_weights = 0
        self.stale_weights = 0
        self.gated_weights = 0          # candidates the identifier's gate held back
        self.weights_database = -1     # database index of the newest weights accepted
        self.last_rejection = ""
        self.max_hold = p["max_hold_simulated"]
        self.resumed_at = -1            # sample index the handover continued from (-1: none)
        self._started = False           # whether this node has sent a command
        self._pending = collections.deque()   # desired chunks held until the stage listens
        self._pending_samples = 0
        self.dropped_desired = 0
        self.stale_desired = 0
        self.inactive_desired = 0       # desired chunks that came while deactivated: not commanded
        self._born_ns = self.get_clock().now().nanoseconds
        self._topic = topic = axis_topics(self, self.axis)
        self.command_pub = self.create_publisher(SampleChunk, topic("command"), qos.stream())
        self.database_pub = self.create_publisher(Database, topic("database"),
                                                  qos.stream(qos.DATABASE_DEPTH))
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(SampleChunk, topic("desired"), self.on_desired, qos.stream())
        self.create_subscription(SampleChunk, topic("measured"), self.on_measured, qos.stream())
        self.create_subscription(Weights, topic("weights"), self.on_weights, qos.latched())
        self.create_timer(1.0, self.publish_diagnostics)
        if self.wait.wait_s > 0:
            self.create_timer(0.02, self._release_held)
        self.handover = None
        self._found: Handover | None = None       # a predecessor's record, until the stage says where it stopped
        self._found_deadline = 0.0
        # The input the stage's amplifier holds: where a predecessor stopped (a restart of this
        # node), or samples it held through instead of our commands (a restart of the stage).
        self.create_subscription(SampleChunk, topic("held_input"), self.on_held_input, qos.latched())
        if p["handover_file"]:
            self._take_over(p["handover_file"], p["handover_max_age"], p["handover_wait"])
        if p["initial_weights"] and (self._found is None or self._found.weights is None):
            self._load_initial_weights(p["initial_weights"])
        self.get_logger().info(
            f"axis {self.axis}: N_k = {self.core.database_size}, x in [{p['x_min']}, {p['x_max']}] V, "
            f"{self.structure.n_parameters} model parameters; "
            + ("compensating from the first sample" if self.core.compensating else
               f"uncompensated (nominal gain {p['nominal_gain']:.4g}) until the first weights"))
        self.readiness = ReadyAnnouncer(self, p["ready_when"])

    def _retune(self, changes: dict) -> str | None:
        """ros2 param set slew_rate: the limit applies from the next command on."""
        try:
            self.core.set_slew_rate(changes["slew_rate"])
        except ModelError as exc:
            return str(exc)
        self.get_logger().info(f"slew_rate {changes['slew_rate']:g} V/s from sample {self.core.next_sample_index} on")
        return None

    def _load_initial_weights(self, path: str) -> None:
        """Compensate from the first sample with the weights of a file (a parameter error if unusable)."""
        weights, meta = load_weights(path)
        reason = self.core.offer_weights(weights, label=FILE_WEIGHTS_LABEL)
        if reason is not None:
            raise ModelError(f"initial_weights {path}: {reason}")
        self.get_logger().info(f"initial weights from {path} ({meta.get('source', 'no source recorded')})")

    def _take_over(self, path: str, max_age: float, wait: float) -> None:
        """Find a predecessor's handover record (if it died recently); resume once the stage says where it stopped.

        The record is rewritten before every chunk is published; a SIGKILL before the
        middleware sent that chunk leaves a record one chunk ahead of the stage (never
        behind). The stage reports the input it holds when commands stop
        (``<axis>/held_input``), and the record keeps the write before the last: the first
        command waits (at most ``wait`` seconds) for that report and resumes from the
        record that matches it.
        """
        self._handover_path = path
        found, why = read_handover(path, self.structure, self.axis, max_age)
        if found is None:
            self.get_logger().info(f"no handover: {why}")
        else:
            self._found = found
            self._found_deadline = time.monotonic() + wait
        try:
            self.handover = HandoverWriter(path, self.structure, self.axis)
        except OSError as exc:
            raise ModelError(f"handover_file {path!r} cannot be written: {exc}") from exc

    def on_held_input(self, msg: SampleChunk) -> None:
        if len(msg.values) != 1 or not np.isfinite(msg.values[0]):
            return
        if self._found is None:
            self.holds.reported(int(msg.first_sample_index), float(msg.values[0]))
            self._follow_hold()
            return
        choice = record_for_stage(self._found, int(msg.first_sample_index) + 1, float(msg.values[0]))
        if choice is not None:          # None: a latched report of an earlier stop
            self._resume(*choice)
            self._flush_pending()

    def _follow_hold(self) -> None:
        """Once a held-input report and a gap in the measurements belong together: the inverse's
        operator memory follows what the actuator received (FeedforwardCompensator.follow_hold).
        """
        due = self.holds.due()
        if due is None:
            return
        held_from, value, resumed_at = due
        next_command = self.core.next_sample_index
        try:
            reason = self.core.follow_hold(held_from, value, resumed_at,
                                           lambda first, n: self.history.commands(first, n, next_command),
                                           self.max_hold)
        except ModelError as exc:
            reason = str(exc)
        what = f"the stage held {value:.4f} V over samples {held_from}..{resumed_at - 1} instead of our commands"
        if reason is None:
            self.get_logger().warning(f"{what}: the inverse's operator memory now follows the actuator's")
        else:
            self.get_logger().error(f"{what}; the inverse cannot follow: {reason}")

    def _resume(self, found: Handover, note: str) -> None:
        """Continue from ``found``: the stage holds its last command and has its operator state."""
        self._found = None
        # Weights that arrived meanwhile (latched) are at least as new as the record's.
        weights = found.weights if found.weights_database > self.weights_database else None
        reason = self.core.resume(found.next_sample_index, found.state, found.last_command, weights,
                                  found.weights_database)
        if reason is None and weights is not None:
            self.weights_database = found.weights_database
        self.resumed_at = found.next_sample_index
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
        published_ns = stamp_ns(msg.header.stamp)
        if published_ns and published_ns < self._born_ns - self.history.tolerance_ns:
            # Published before this node existed (history replayed to a restarted compensator):
            # the time of these samples has passed and the stage held its input through them.
            # Commanding them now would replay the outage as a burst.
            self.stale_desired += 1
            self.get_logger().info(f"desired {msg.first_sample_index}.. was published before this node started: "
                                   "not commanded", throttle_duration_sec=5.0)
            return
        if not self._started:
            # Commands sent before the stage's reader has matched this publisher are not
            # reliably delivered to it later (late-joiner history, eProsima/Fast-DDS#3822),
            # and a stage that misses them holds its input through them. So the first
            # command waits until every subscriber the graph knows has matched.
            self._pending.append(msg)
            self._pending_samples += len(msg.values)
            while self._pending_samples > self.history.size:
                self.dropped_desired += 1
                self._pending_samples -= len(self._pending.popleft().values)
            self._flush_pending()
            return
        self._submit(msg)

    def _submit(self, msg: SampleChunk) -> None:
        if not self.wait.hold(int(msg.first_sample_index), len(msg.values), msg, time.monotonic()):
            self._answer(msg)

    def _release_held(self) -> None:
        """Command the held chunks once the weights they wait for are in (or the wait timed out)."""
        for msg, timed_out in self.wait.release(time.monotonic()):
            if timed_out is not None:
                self.get_logger().warning(f"weights of database {timed_out} not in after {self.wait.wait_s:g} s: "
                                          "commanding on with the weights in effect", throttle_duration_sec=5.0)
            self._answer(msg)

    def _flush_pending(self) -> None:
        if self._started or not self._pending:
            return
        if self._found is not None:
            if time.monotonic() < self._found_deadline:
                return                  # the stage's report of its held input decides where to resume
            self._resume(self._found, f"; the stage did not report the input it holds within "
                                      f"{self.get_parameter('handover_wait').value:g} s: trusting the record")
        matched = self.command_pub.get_subscription_count()
        if matched == 0 or matched < self.count_subscribers(self.command_pub.topic_name):
            return
        self._started = True
        while self._pending:
            self._answer(self._pending.popleft())
        self._pending_samples = 0

    def _answer(self, msg: SampleChunk) -> None:
        first = int(msg.first_sample_index)
        self.wait.commanded(first)
        if first < self.core.next_sample_index:
            self.repeated_chunks += 1   # history replayed to a late-matched reader: already done
            return
        if first != self.core.next_sample_index:
            # Lost desired chunks (or a start mid-stream without handover): the amplifier has
            # held its input through them, and so does the inverse's state.
            self.desired_gaps += 1
            self.get_logger().warning(f"desired chunk starts at {first}, expected {self.core.next_sample_index}: "
                                      "the stage held its input in between", throttle_duration_sec=5.0)
            self.core.skip_to(first, self.max_hold)
        x = self.core.command(chunk_values(msg))
        now = self.get_clock().now()
        self.history.store(first, x, now.nanoseconds)
        out = chunk_to_msg(SampleChunk(), self.axis, first, x, self.sample_time, msg.final)
        out.header.stamp = now.to_msg()
        out.header.frame_id = self.frame_id
        if self.handover is not None:
            # Written before the chunk is published: a kill in between leaves the record one chunk
            # ahead of the stage (its previous slot then matches the stage's report), never behind.
            core = self.core
            self.handover.write(core.next_sample_index, core.last_command, core.peek_state(),
                                core.weights_in_effect, core.weights_label)
        self.command_pub.publish(out)

    def on_measured(self, msg: SampleChunk) -> None:
        now = time.monotonic()
        # A pause this node made itself (holding commands for due weights) is not a sensor silence.
        quiet_since = None if self.last_measurement is None else max(self.last_measurement, self.wait.released_at)
        if self.measurement_timeout and quiet_since is not None and now - quiet_since > self.measurement_timeout:
            dropped = self.core.discard_partial_database()
            filling = None if self._measured_end is None else (self._measured_end - 1) // self.core.database_size
            if dropped and filling is not None:
                self.wait.answer(filling)       # its weights will never come: nothing waits for them
            self.sensor_silences += 1
            self.get_logger().warning(f"no measurement for {now - self.last_measurement:.2f} s: the partial "
                                      f"database {filling} ({dropped} samples) is discarded",
                                      throttle_duration_sec=5.0)
        self.last_measurement = now
        first = int(msg.first_sample_index)
        if self._measured_end is not None and first > self._measured_end:
            self.holds.measured_gap(self._measured_end, first)
            self._follow_hold()
        y = chunk_values(msg)
        x, refused = self.history.pair(first, y.shape[0], self.core.next_sample_index, stamp_ns(msg.header.stamp))
        if refused == FOREIGN:
            # Measured before this node's command for these samples was sent: the response to a
            # predecessor's command (replayed history after a restart).
            self.core.discard_partial_database()
        if refused:
            self.get_logger().info(f"measurement {first}..{first + y.shape[0] - 1}: {refused}, not used",
                                   throttle_duration_sec=5.0)
            return
        try:
            databases = self.core.record(first, x, y)
            self._measured_end = first + y.shape[0]
        except ModelError as exc:
            self.rejected_measurements += 1
            self.get_logger().warning(f"measurement rejected: {exc}", throttle_duration_sec=5.0)
            return
        for database in databases:
            out = database_to_msg(database, Database(), self.axis, self.sample_time, self.structure.output_unit)
            out.header.stamp = self.get_clock().now().to_msg()
            out.header.frame_id = self.frame_id
            self.database_pub.publish(out)
            self.databases_published += 1

    def on_weights(self, msg: Weights) -> None:
        try:
            self._on_weights(msg)
        finally:
            # Any answer for a database (taken, held back by the gate, rejected) releases what waits for it.
            self.wait.answer(int(msg.database_index))
            self._release_held()

    def _on_weights(self, msg: Weights) -> None:
        if msg.status == Weights.STATUS_GATED:
            # The identifier's validation gate held this candidate back: the weights in effect stay.
            self.gated_weights += 1
            self.get_logger().info(f"weights of database {msg.database_index} held back by the identifier's "
                                   "validation gate", throttle_duration_sec=5.0)
            return
        if msg.database_index <= self.weights_database:
            # A restarted identifier re-identifies from the replayed (transient_local) database
            # history and republishes weights of old databases: keep the newer ones in effect.
            self.stale_weights += 1
            self.get_logger().info(f"weights of database {msg.database_index} ignored: those of database "
                                   f"{self.weights_database} are newer", throttle_duration_sec=5.0)
            return
        apply_at = self.core.weights_take_effect(msg.database_index, self.weights_delay)
        try:
            weights = weights_from_msg(msg)
            late_before = self.core.late_weights
            reason = self.core.offer_weights(weights, apply_at, label=int(msg.database_index))
        except ModelError as exc:
            reason = str(exc)
        if reason is None:
            self.weights_database = int(msg.database_index)
            when = (f"at sample {apply_at}" if apply_at is not None and self.core.late_weights == late_before
                    else f"now, before sample {self.core.next_sample_index}"
                    + (" (late)" if self.core.late_weights > late_before else ""))
            self.get_logger().info(f"weights of database {msg.database_index} (window {msg.window_size}) "
                                   f"accepted: in effect {when}")
        else:
            self.rejected_weights += 1
            self.last_rejection = reason
            self.get_logger().warning(f"weights of database {msg.database_index} rejected: {reason}")

    def publish_diagnostics(self) -> None:
        self._flush_pending()           # the stage may have matched after the planner's last chunk
        problems = []
        if self.rejected_weights:
            problems.append(f"{self.rejected_weights} weight sets rejected")
        if self.core.held_samples:
            problems.append(f"{self.core.held_samples} non-finite y_d held")
        if self.desired_gaps or self.history.unpaired:
            problems.append("sample gaps")
        if self.dropped_desired:
            problems.append(f"{self.dropped_desired} desired chunks dropped waiting for the stage")
        if self.sensor_silences:
            problems.append(f"{self.sensor_silences} sensor silences")
        message = "; ".join(problems) or ("compensating" if self.core.compensating else "nominal gain")
        values = {
            "samples": self.core.next_sample_index, "compensating": self.core.compensating,
            "weight_swaps": self.core.weights_swaps, "rejected_weights": self.rejected_weights,
            "stale_weights": self.stale_weights, "gated_weights": self.gated_weights,
            "late_weights": self.core.late_weights, "last_rejection": self.last_rejection,
            "clipped_samples": self.core.clipped_samples, "held_samples": self.core.held_samples,
            "desired_gaps": self.desired_gaps, "unpaired_measurements": self.history.unpaired,
            "repeated_chunks": self.repeated_chunks, "databases_published": self.databases_published,
            "sensor_silences": self.sensor_silences, "holds_followed": self.holds.followed,
            "unaligned_samples": self.core.unaligned_samples,   # measured, but before a database boundary
            "foreign_measurements": self.history.foreign,
            "resumed_at": self.resumed_at,     # sample the handover continued from; -1 = none
            "waiting_for_stage": not self._started and bool(self._pending),
            "dropped_desired": self.dropped_desired,
            "stale_desired": self.stale_desired,       # published before this node started: skipped
            "inactive_desired": self.inactive_desired, "lifecycle_state": self.lifecycle_state,
            "weights_waits": self.wait.waits, "weights_wait_timeouts": self.wait.timeouts,
        }
        publish_diagnostics(self, self.diagnostics_pub, [status(
            f"piezo_compensator: axis {self.axis}", self.frame_id, WARN if problems else OK, message, values)])


def main(args=None):
    return run_node(CompensatorNode, "compensator", args)


if __name__ == "__main__":
    sys.exit(main())
