# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator on its three streams (desired in, measured in, weights in), without ROS.

:class:`FeedforwardCompensator` is the maths (Γ⁻¹, swaps, databases); this class is what a
compensator must do with streams that arrive late, repeated, with gaps, from restarted
peers: hold desired chunks until they may be commanded (:class:`DesiredQueue`), pair each
measurement with the command sent for its samples, end a database at a gap or a sensor
silence, follow the input the stage held, refuse stale or invalid weights. The ROS node
converts messages, publishes what this returns and logs what it reports; an offline loop
could drive it the same way.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.log import Log, no_log
from piezo_hysteresis.model.weights import MPIWeights
from piezo_hysteresis.runtime.command_history import FOREIGN, CommandHistory
from piezo_hysteresis.runtime.compensator import Database, FeedforwardCompensator
from piezo_hysteresis.runtime.stage_holds import StageHolds
from piezo_hysteresis.runtime.desired_queue import DesiredQueue
from piezo_hysteresis.runtime.learning import LineLearning
from piezo_hysteresis.runtime.preview import PreviewChain

#: The /diagnostics key of the next sample the compensator will command: the planner reads
#: it to resume a restarted loop where the commands stopped.
NEXT_SAMPLE_KEY = "samples"


class CompensatorStreams:
    """One axis' compensator between its streams.

    Parameters
    ----------
    core : FeedforwardCompensator
    history_samples : int
        Commands kept for pairing with late measurements.
    causality_tolerance_s : float
        A measurement stamped more than this before the command for its samples answers a
        predecessor's command (replayed after a restart) [s].
    weights_wait_s, weights_delay :
        As :class:`DesiredQueue` (hold the samples where due weights take effect).
    measurement_timeout_s : float
        A longer pause in the measurements ends the database being filled (on a real stage
        the input is held and creep goes on); 0 = off (a stage whose time runs with its
        commands, the simulated one) [s, wall time].
    max_hold : int
        Longest run of samples without a command simulated as the input held.
    born_ns : int
        When this node started [ns]: desired chunks stamped more than ``causality_tolerance_s``
        before it are replayed history (refused by the queue).
    log : Log, optional
    chain : PreviewChain, optional
        The dynamics around the hysteresis, inverted with preview (``runtime.preview``): the
        core then inverts the target d samples ahead, the commands go through the drive-side
        inverse and the limits, and a measurement pairs with the core sample d earlier.
    learning : LineLearning, optional
        A correction learnt across the periods of a periodic scan (``runtime.learning``), added
        to the target before everything else.

    The defaults are the compensator node's (``piezo_compensator.parameters``): build it
    with :meth:`from_params` from those.
    """

    def __init__(self, core: FeedforwardCompensator, *, history_samples: int, causality_tolerance_s: float,
                 weights_wait_s: float, weights_delay: int, measurement_timeout_s: float, max_hold: int,
                 born_ns: int = 0, log: Log | None = None, chain: PreviewChain | None = None,
                 learning: LineLearning | None = None):
        self.core = core
        self.learning = learning
        self.chain = chain
        self.delay = chain.delay if chain is not None else 0
        tolerance_ns = int(causality_tolerance_s * 1e9)
        self.history = CommandHistory(history_samples, tolerance_ns)
        self.queue = DesiredQueue(history_samples, weights_wait_s, weights_delay, core.database_size, born_ns,
                                  tolerance_ns)
        self.holds = StageHolds()
        self.weights_delay = int(weights_delay)
        self.measurement_timeout_s = float(measurement_timeout_s)
        self.max_hold = int(max_hold)
        self.log = log or no_log
        self.accepted_database = -1      # database index of the newest weights accepted
        self.resumed_at = -1            # sample index a handover continued from (-1: none)
        self.last_rejection = ""
        self.desired_gaps = self.repeated_chunks = 0
        self.sensor_silences = self.rejected_measurements = self.databases = 0
        self.rejected_weights = self.stale_weights = self.gated_weights = 0
        self._measured_end: int | None = None     # sample after the last measurement recorded
        self._last_measurement: float | None = None   # when it came [s, monotonic]

    @classmethod
    def from_params(cls, core: FeedforwardCompensator, params: dict, born_ns: int = 0, log: Log | None = None,
                    chain: PreviewChain | None = None, learning: LineLearning | None = None) -> "CompensatorStreams":
        """From parameter values named as the compensator node's."""
        return cls(core, history_samples=params["history_samples"],
                   causality_tolerance_s=params["causality_tolerance"], weights_wait_s=params["weights_wait"],
                   weights_delay=params["weights_delay"], measurement_timeout_s=params["measurement_timeout"],
                   max_hold=params["max_hold_simulated"], born_ns=born_ns, log=log, chain=chain, learning=learning)

    def take_over(self, found) -> str | None:
        """Continue from a predecessor's handover record ``found`` (runtime.handover.Handover):
        its operator state, last command and, unless newer ones arrived meanwhile (latched),
        its weights. Returns the reason if those weights were refused (the state is taken).
        """
        weights = found.weights if found.weights_database > self.accepted_database else None
        reason = self.core.resume(found.next_sample_index, found.state, found.last_command, weights,
                                  found.weights_database)
        if reason is None and weights is not None:
            self.accepted_database = found.weights_database
        if self.chain is not None:
            self.chain.resume(found.last_command)
        self.resumed_at = found.next_sample_index
        return reason

    def resent(self, first: int, x: np.ndarray, sent_ns: int) -> None:
        """A predecessor's last chunk, commanded again after a takeover (Takeover.expired): its
        measurements pair with it (the core skips them: they precede the resume point).
        """
        self.history.store(int(first), np.asarray(x, dtype=np.float64), sent_ns)

    # desired -> commands ------------------------------------------------------------
    def command(self, first: int, y_desired: np.ndarray, sent_ns: int, preview: np.ndarray = ()
                ) -> np.ndarray | None:
        """Commands x for desired samples first .. first + n - 1 (shape (n,)), or None if done before.

        Samples already commanded (history replayed to a late reader) are not commanded
        again; a chunk after a gap (lost desired chunks, or a start mid-stream) first
        advances the state through the gap with the input held, as the amplifier did.
        ``preview``: y_d of the samples after the chunk (what the dynamics chain needs).
        """
        first = int(first)
        core = self.core
        self.queue.commanded(first)
        if first < core.next_sample_index:
            self.repeated_chunks += 1
            return None
        if first != core.next_sample_index:
            self.desired_gaps += 1
            self.log("warning", "desired gap", f"desired chunk starts at {first}, expected "
                     f"{core.next_sample_index}: the stage held its input in between")
            core.skip_to(first, self.max_hold)
            if self.chain is not None:
                self.chain.reset_target_history()
        if self.learning is not None:
            preview = self.learning.ahead(first + len(y_desired), preview)
            y_desired = self.learning.target(first, y_desired)
        if self.chain is None:
            x = core.command(y_desired)
            self.history.store(first, x, sent_ns)
            return x
        # The core inverts the target d samples ahead; the actuator's hysteresis gets h.
        u, h = self.chain.commands(core.command(self.chain.targets(y_desired, np.asarray(preview, dtype=float))))
        self.history.store(first, h, sent_ns)
        return u

    # measured -> databases ----------------------------------------------------------
    def measured(self, first: int, y: np.ndarray, stamp_ns: int, now_s: float) -> list[Database]:
        """Pair measured samples first .. first + n - 1 with their commands; the databases they complete.

        ``stamp_ns`` is the measurement's stamp (0: unknown), ``now_s`` the time it arrived
        [s, monotonic].
        """
        first = int(first)
        core = self.core
        if self.learning is not None:
            self.learning.measured(first, y)               # the tracking error, in command time
        if self.chain is not None:
            first, y = self.chain.measured(first, y)      # through G^-1 with a resonance
            if not y.size:
                return []
        if self.delay:
            # y(k) answers the hysteresis input of core sample k - d (runtime.preview).
            first -= self.delay
            if first < 0:
                y = np.asarray(y)[-first:]
                first = 0
                if not y.size:
                    return []
        # A pause this node made itself (holding commands for due weights) is not a silence.
        if self._last_measurement is not None and self.measurement_timeout_s:
            quiet = now_s - max(self._last_measurement, self.queue.released_at)
            if quiet > self.measurement_timeout_s:
                self._silence(now_s - self._last_measurement)
        self._last_measurement = now_s
        if self._measured_end is not None and first > self._measured_end:
            self.holds.measured_gap(self._measured_end, first)
            self.follow_hold()
        x, refused = self.history.pair(first, len(y), core.next_sample_index, stamp_ns)
        if refused:
            if refused == FOREIGN:
                # The response to a predecessor's command (its stage's history, replayed).
                core.discard_partial_database()
            self.log("info", "unpaired", f"measurement {first}..{first + len(y) - 1}: {refused}, not used")
            return []
        try:
            done = core.record(first, x, y)
        except ModelError as exc:
            self.rejected_measurements += 1
            self.log("warning", "rejected measurement", f"measurement rejected: {exc}")
            return []
        self._measured_end = first + len(y)
        self.databases += len(done)
        return done

    def _silence(self, seconds: float) -> None:
        dropped = self.core.discard_partial_database()
        filling = None if self._measured_end is None else (self._measured_end - 1) // self.core.database_size
        if dropped and filling is not None:
            self.queue.answer(filling)          # its weights will never come: nothing waits for them
        self.sensor_silences += 1
        self.log("warning", "silence", f"no measurement for {seconds:.2f} s: the partial database {filling} "
                 f"({dropped} samples) is discarded")

    def held_input(self, last_commanded: int, value: float) -> None:
        """The stage's report: it holds ``value`` [V], the last sample it was commanded is ``last_commanded``."""
        if np.isfinite(value):
            self.holds.reported(last_commanded, value)
            self.follow_hold()

    def follow_hold(self) -> None:
        """Once a held-input report and a gap in the measurements belong together, the inverse's
        operator memory follows what the actuator received (FeedforwardCompensator.follow_hold).
        """
        due = self.holds.due()
        if due is None:
            return
        held_from, value, resumed_at = due
        if self.chain is not None:
            self.chain.resume(value)                       # the amplifier's input now
        next_command = self.core.next_sample_index
        try:
            reason = self.core.follow_hold(held_from, value, resumed_at,
                                           lambda start, n: self.history.commands(start, n, next_command),
                                           self.max_hold)
        except ModelError as exc:
            reason = str(exc)
        what = f"the stage held {value:.4f} V over samples {held_from}..{resumed_at - 1} instead of our commands"
        if reason is None:
            self.log("warning", "hold", f"{what}: the inverse's operator memory now follows the actuator's")
        else:
            self.log("error", "hold", f"{what}; the inverse cannot follow: {reason}")

    # weights -------------------------------------------------------------------------
    def weights(self, database_index: int, weights: MPIWeights | None, *, gated: bool = False,
                invalid: str = "", window_size: int = 0) -> None:
        """The identifier's answer for database ``database_index``.

        ``gated``: its validation gate held the candidate back (the weights in effect stay);
        ``invalid``: the message could not be turned into weights (the reason). Weights of a
        database no newer than those in effect (a restarted identifier republishing) are
        ignored; others take effect at their fixed sample (``weights_delay`` after their
        database) or at once if that has passed. Any answer releases what waits for it.
        """
        index = int(database_index)
        try:
            self._weights(index, weights, gated, invalid, window_size)
        finally:
            self.queue.answer(index)

    def _weights(self, index, weights, gated, invalid, window_size) -> None:
        core = self.core
        if gated:
            self.gated_weights += 1
            self.log("info", "gated", f"weights of database {index} held back by the identifier's validation gate")
            return
        if index <= self.accepted_database:
            self.stale_weights += 1
            self.log("info", "stale weights", f"weights of database {index} ignored: those of database "
                     f"{self.accepted_database} are newer")
            return
        apply_at = core.weights_take_effect(index, self.weights_delay)
        late_before = core.late_weights
        reason = invalid or (None if weights is not None else "the answer carries no weights")
        if reason is None:
            try:
                reason = core.offer_weights(weights, apply_at, database=index)
            except ModelError as exc:
                reason = str(exc)
        if reason is not None:
            self.rejected_weights += 1
            self.last_rejection = reason
            self.log("warning", f"rejected {index}", f"weights of database {index} rejected: {reason}")
            return
        self.accepted_database = index
        late = core.late_weights > late_before
        when = (f"at sample {apply_at}" if apply_at is not None and not late
                else f"now, before sample {core.next_sample_index}" + (" (late)" if late else ""))
        self.log("info", f"accepted {index}", f"weights of database {index} (window {window_size}) accepted: "
                 f"in effect {when}")

    # diagnostics ---------------------------------------------------------------------
    def problems(self) -> list[str]:
        """What an operator should look at (empty when all is well)."""
        core, problems = self.core, []
        if self.rejected_weights:
            problems.append(f"{self.rejected_weights} weight sets rejected")
        if core.held_samples:
            problems.append(f"{core.held_samples} non-finite y_d held")
        if self.desired_gaps or self.history.unpaired:
            problems.append("sample gaps")
        if self.sensor_silences:
            problems.append(f"{self.sensor_silences} sensor silences")
        if self.queue.dropped:
            problems.append(f"{self.queue.dropped} desired chunks dropped waiting for the stage")
        return problems

    def counters(self) -> dict:
        """The counts /diagnostics shows, by name."""
        core = self.core
        return {
            NEXT_SAMPLE_KEY: core.next_sample_index, "compensating": core.compensating,
            "weight_swaps": core.weights_swaps, "rejected_weights": self.rejected_weights,
            "stale_weights": self.stale_weights, "gated_weights": self.gated_weights,
            "late_weights": core.late_weights, "last_rejection": self.last_rejection,
            "clipped_samples": core.clipped_samples, "held_samples": core.held_samples,
            "desired_gaps": self.desired_gaps, "unpaired_measurements": self.history.unpaired,
            "repeated_chunks": self.repeated_chunks, "databases_published": self.databases,
            "sensor_silences": self.sensor_silences, "holds_followed": self.holds.followed,
            "rejected_measurements": self.rejected_measurements,
            "unaligned_samples": core.unaligned_samples,    # measured, but before a database boundary
            "foreign_measurements": self.history.foreign,
            "weights_waits": self.queue.waits, "weights_wait_timeouts": self.queue.timeouts,
            "waiting_for_stage": self.queue.waiting_for_stage, "dropped_desired": self.queue.dropped,
            "stale_desired": self.queue.stale,          # published before this node started: not commanded
            "resumed_at": self.resumed_at,      # sample a handover continued from; -1 = none
        }
