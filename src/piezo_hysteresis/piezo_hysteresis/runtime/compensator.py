# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator's core: feedforward x = Γ⁻¹[y_d], weight swaps, limits and databases (Fig. 1, Fig. 3 A)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_scalar, finite_vector
from piezo_hysteresis.model.forward import simulate
from piezo_hysteresis.model.inverse import InverseModel
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.weights import MPIWeights


#: ``weights_database`` while the nominal gain commands, and of weights loaded from a file.
NOMINAL_GAIN, FROM_FILE = -1, -2


@dataclass(frozen=True)
class Database:
    """N_k consecutive samples of drive and measurement (what the Database message carries)."""

    index: int
    first_sample_index: int
    x: np.ndarray
    y: np.ndarray
    initial_state: OperatorState | None = None   # operator state before x[0] (None: unknown)


class FeedforwardCompensator:
    """Owns the inverse model and the database being filled.

    Before the first accepted weights the command follows y_d through the nominal gain
    (the linear model ``y - y_c = gain * (x - x_c)`` about the centres of the structure's
    ranges; ``y = gain * x`` in the paper); the paper compensates only after the first
    database. Every command is clipped into ``x_limits``.

    Parameters
    ----------
    structure : ModelStructure
        The structure every incoming weight set must match.
    nominal_gain : float
        y per x before the first weights [output unit / V].
    x_limits : (float, float)
        Amplifier input range [V].
    database_size : int
        N_k samples per database.
    slope_eps : float
        Lower bound on inverse-superposition partial sums required of incoming weights.
    slew_rate : float, optional
        Largest rate of change of the command [V/s]; None = unlimited.
    rest_input : float
        The amplifier input before the first command [V] (0: the amplifier is off), moved
        into ``x_limits``; the operator state starts relaxed there and the first command is
        slew-limited from it.
    """

    def __init__(self, structure: ModelStructure, nominal_gain: float, x_limits: tuple[float, float],
                 database_size: int, slope_eps: float = 0.0, slew_rate: float | None = None,
                 rest_input: float = 0.0):
        if int(database_size) < structure.n_parameters:
            raise ModelError(f"database size N_k = {database_size} is below the {structure.n_parameters} unknowns")
        self.structure = structure
        self.nominal = MPIWeights.nominal(structure, finite_scalar(nominal_gain, "nominal gain"))
        max_step = None if slew_rate is None else finite_scalar(slew_rate, "slew rate") * structure.sample_time
        self.inverse = InverseModel(self.nominal, x_limits=x_limits, max_step=max_step, rest_input=rest_input)
        self.database_size = int(database_size)
        self.slope_eps = float(slope_eps)
        self.compensating = False
        self.weights_swaps = 0
        self.clipped_samples = 0
        self.held_samples = 0
        self.late_weights = 0
        self.repeated_samples = 0
        self._queued: tuple[int, MPIWeights, int] | None = None   # (apply at, weights, database)
        self.weights_database = NOMINAL_GAIN   # the database the weights in effect were identified on
        self.unaligned_samples = 0
        self._next_command = 0          # sample index of the next command
        self._db_x = np.empty(self.database_size)
        self._db_y = np.empty(self.database_size)
        self._db_fill = 0               # samples in the database being filled
        self._next_record: int | None = None   # sample index expected next by record()
        self._boundary_states: dict[int, OperatorState] = {}   # database index -> state before its first sample

    @classmethod
    def from_params(cls, structure: ModelStructure, params: dict) -> "FeedforwardCompensator":
        """A compensator from parameter values named as the compensator node's (``nominal_gain``,
        ``x_min``, ``x_max``, ``database_size``, ``slope_eps``, ``slew_rate``, ``rest_input``):
        the node and the offline runs build it alike.
        """
        if not params["x_min"] < params["x_max"]:
            raise ModelError(f"x_min = {params['x_min']} must be below x_max = {params['x_max']}")
        return cls(structure, params["nominal_gain"], (params["x_min"], params["x_max"]), params["database_size"],
                   params["slope_eps"], params["slew_rate"], params.get("rest_input", 0.0))

    @property
    def next_sample_index(self) -> int:
        return self._next_command

    @property
    def queued_weights_at(self) -> int | None:
        """Sample at which queued weights take effect (None if none are queued)."""
        return None if self._queued is None else self._queued[0]

    @property
    def x_limits(self) -> tuple[float, float]:
        return self.inverse.x_limits

    # weights ------------------------------------------------------------------
    def set_slew_rate(self, slew_rate: float | None) -> None:
        """Change the slew limit [V/s] from the next command on (None: unlimited)."""
        if slew_rate is None:
            self.inverse.max_step = None
            return
        rate = finite_scalar(slew_rate, "slew rate")
        if rate <= 0:
            raise ModelError(f"slew rate must be > 0, got {rate!r}")
        self.inverse.max_step = rate * self.structure.sample_time

    def offer_weights(self, weights: MPIWeights, apply_at: int | None = None, database: int = NOMINAL_GAIN
                      ) -> str | None:
        """Queue ``weights`` for the sample ``apply_at`` (or the next sample); returns the reason if refused.

        Checked now: structure equal to this compensator's, every value finite (done on
        construction of :class:`MPIWeights`), Kuhnen's constraints. Refused weights leave
        the current ones in place. Accepted weights take effect exactly at sample
        ``apply_at`` -- a fixed point in the sample stream, so that a run does not depend on
        how long the weights took to arrive -- or at the next sample when that has passed
        (counted in ``late_weights``). A newer offer replaces a queued one. ``database`` (the
        index of the database they were identified on; :data:`FROM_FILE` for a weights file)
        is reported by :attr:`weights_database` while they are in effect.
        """
        problem = weights.structure.mismatch(self.structure)
        if problem is not None:
            return f"structure does not match: {problem}"
        violations = weights.violations(self.slope_eps)
        if violations:
            return "constraints violated: " + "; ".join(violations)
        if apply_at is None or apply_at <= self._next_command:
            if apply_at is not None and apply_at < self._next_command:
                self.late_weights += 1
            self._swap(weights, database)
        else:
            self._queued = (int(apply_at), weights, int(database))
        return None

    def _swap(self, weights: MPIWeights, database: int) -> None:
        self.inverse.set_weights(weights)
        self.weights_database = database
        self.compensating = True
        self.weights_swaps += 1
        self._queued = None

    def discard_partial_database(self) -> int:
        """Drop the samples of the database being filled (e.g. after sensor silence); returns how many.

        The next database starts at the next multiple of N_k.
        """
        dropped = self._db_fill
        self._db_fill = 0
        return dropped

    def database_end(self, database_index: int) -> int | None:
        """Sample index just after database ``database_index``: (i + 1) N_k (None for i < 0)."""
        index = int(database_index)
        return None if index < 0 else (index + 1) * self.database_size

    def weights_take_effect(self, database_index: int, weights_delay: int) -> int | None:
        """The sample from which weights identified on database ``database_index`` command.

        ``weights_delay`` samples after the database's end: a fixed point of the sample
        stream, so a run does not depend on when the identifier answered (the ROS loop and
        the offline loop use this one rule). None -- from the next sample on -- for
        ``weights_delay`` < 0, a negative index, or weights that arrive before the first
        command (a compensator started after the identifier published).
        """
        end = self.database_end(database_index)
        if weights_delay < 0 or end is None or self._next_command == 0:
            return None
        return end + int(weights_delay)

    # commands -----------------------------------------------------------------
    def command(self, y_desired: np.ndarray) -> np.ndarray:
        """Commands for consecutive desired samples, shape (n,) -> (n,); advances the sample index.

        A non-finite y_d(k) never reaches the output: the previous command is held for that
        sample (the operator state follows the held command) and counted in ``held_samples``.
        """
        y_desired = np.asarray(y_desired, dtype=np.float64)
        if y_desired.ndim != 1:
            raise ModelError(f"y_d must be 1-D, got shape {y_desired.shape}")
        n_k, k = self.database_size, self._next_command
        if self._queued is None and k % n_k and k % n_k + y_desired.shape[0] <= n_k:
            # The common chunk: inside one database, no swap due -- one compiled call.
            x, clipped, held = self.inverse.command_chunk(y_desired)
            self.clipped_samples += clipped
            self.held_samples += held
            self._next_command += x.shape[0]
            return x
        x = np.empty_like(y_desired)
        start = 0
        while start < x.shape[0]:
            # One compiled call up to the next weight swap or database start.
            k = self._next_command + start
            if k % self.database_size == 0:
                # Database k / N_k starts here: keep the state the identifier will start it from.
                self._boundary_states[k // self.database_size] = self.inverse.state
                while len(self._boundary_states) > 16:
                    del self._boundary_states[min(self._boundary_states)]
            end = min(x.shape[0], start + self.database_size - k % self.database_size)
            if self._queued is not None:
                if self._queued[0] <= self._next_command + start:
                    self._swap(self._queued[1], self._queued[2])
                else:
                    end = min(end, self._queued[0] - self._next_command)
            part = slice(start, end)
            x[part], clipped, held = self.inverse.command_chunk(y_desired[part])
            self.clipped_samples += clipped
            self.held_samples += held
            start = end
        self._next_command += x.shape[0]
        return x

    def skip_to(self, next_sample_index: int, max_hold: int = 60_000) -> int:
        """Continue at a later sample index after desired samples that never came.

        The amplifier holds its input through samples it gets no command for, so the
        operator state is advanced through them with the last command held (at most
        ``max_hold`` samples: beyond a minute creep has settled to float precision, as in the
        simulated stage). Returns the number of samples skipped.
        """
        index = int(next_sample_index)
        if index < self._next_command:
            raise ModelError(f"cannot skip back from sample {self._next_command} to {index}")
        skipped = index - self._next_command
        self.inverse.hold_for(min(skipped, int(max_hold)))
        self._next_command = index
        return skipped

    # restart handover ------------------------------------------------------------
    @property
    def last_command(self) -> float:
        """The command of the last sample [V] (what the amplifier holds if no more come)."""
        return self.inverse.last_command

    @property
    def weights_in_effect(self) -> MPIWeights | None:
        """The identified weights commanding now (None while the nominal gain does)."""
        return self.inverse.weights if self.compensating else None

    @property
    def operator_state(self) -> OperatorState:
        """Forward operator state after the last command (weight-independent; see OperatorState)."""
        return self.inverse.state

    def peek_state(self) -> OperatorState:
        """:attr:`operator_state` without copies, for reading at once (see InverseModel.peek_state)."""
        return self.inverse.peek_state()

    def resume(self, next_sample_index: int, state: OperatorState, last_command: float,
               weights: MPIWeights | None = None, weights_database: int = NOMINAL_GAIN) -> str | None:
        """Take over from a predecessor that commanded samples up to ``next_sample_index - 1``.

        Only before this compensator's first command; measurements of samples before
        ``next_sample_index`` go into no database. The inverse continues from the
        predecessor's operator state and last command, so its hysteresis memory is the
        stage's (a relaxed start would be wrong for every play operator whose threshold the
        trajectory never crosses again). ``weights`` (the ones in effect) are offered as by
        :meth:`offer_weights`; returns the reason if they are refused (the state is taken
        either way).
        """
        if self._next_command != 0 or self._next_record is not None:
            raise ModelError("resume() is only possible before the first command")
        index = int(next_sample_index)
        if index < 0:
            raise ModelError(f"sample index {index} is negative")
        self.inverse.resume(state, last_command)
        self._next_command = index
        # Measurements of the predecessor's samples (its stage's history, replayed to this node
        # after the match) answer commands this node never sent: record() skips them as
        # already seen. Paired with anything, they would make a database of another input.
        self._next_record = index
        return None if weights is None else self.offer_weights(weights, database=weights_database)

    def follow_hold(self, held_from: int, held_input: float, resumed_at: int, commands, max_hold: int = 60_000
                    ) -> str | None:
        """The actuator held ``held_input`` over samples held_from .. resumed_at - 1 instead of
        this compensator's commands for them (the stage restarted, or the commands were lost):
        bring the inverse's operator memory to the actuator's. Returns the reason if it cannot.

        The forward state (weight-independent) is replayed from the last database boundary at
        or before ``held_from``: the commands the actuator received up to ``held_from - 1``,
        the held input (at most ``max_hold`` samples, as :meth:`skip_to`), then the commands
        sent from ``resumed_at`` on, which the stage simulated. Without this the inverse keeps
        the memory of excursions the actuator never made, and compensates wrongly until the
        trajectory wipes them out (the tracking error stayed 2-10x higher for several
        databases after a stage restart).

        Parameters
        ----------
        commands : callable
            ``commands(first, count)`` -> the commands sent for those samples, shape (count,),
            or None if they are not on record (a :class:`CommandHistory`'s, bound to the next
            sample index).
        """
        held_from, resumed_at = int(held_from), int(resumed_at)
        value = finite_scalar(held_input, "held input")
        if held_from == resumed_at:
            return None                         # nothing was held
        if not 0 <= held_from <= resumed_at <= self._next_command:
            return (f"a hold over samples {held_from}..{resumed_at - 1} is outside the commanded samples "
                    f"0..{self._next_command - 1}")
        boundaries = [i for i in self._boundary_states if i * self.database_size <= held_from]
        if not boundaries:
            return f"no operator state on record at or before sample {held_from}"
        start = max(boundaries) * self.database_size
        before = commands(start, held_from - start)
        after = commands(resumed_at, self._next_command - resumed_at)
        if before is None or after is None:
            return f"the commands from sample {start} on are no longer on record"
        held = min(resumed_at - held_from, int(max_hold))
        received = np.concatenate([before, np.full(held, value), after])
        # Sample index of each received value (the hold's beyond max_hold are not simulated).
        index = np.concatenate([np.arange(start, held_from), np.arange(held_from, held_from + held),
                                np.arange(resumed_at, self._next_command)])
        state = self._boundary_states[max(boundaries)]
        # Databases starting after the hold get the state the actuator had there: the
        # identifier starts their operators from it.
        n_k = self.database_size
        cuts = [0, *(int(i) for i in np.flatnonzero((index % n_k == 0) & (index >= resumed_at))), received.size]
        for begin, end in zip(cuts[:-1], cuts[1:]):
            if begin and index[begin] // n_k in self._boundary_states:
                self._boundary_states[index[begin] // n_k] = state
            _, state = simulate(self.nominal, received[begin:end], state)
        self.inverse.resume(state, float(received[-1]))     # never empty: something was held
        return None

    # databases ----------------------------------------------------------------
    def record(self, first_sample_index: int, x: np.ndarray, y: np.ndarray) -> list[Database]:
        """Add measured samples; returns the databases completed by them (usually none or one).

        Database i holds samples i N_k .. (i + 1) N_k - 1, so its index names its place in
        the sample stream: a restarted compensator numbers its databases as its predecessor
        did, and the identifier's replay check and the weights' apply point
        (:meth:`database_end`) stay right across the restart. Samples must be consecutive; a
        gap discards the partial database. Samples before the next multiple of N_k (at a
        start mid-stream, after a gap or a discard) go into no database and are counted in
        ``unaligned_samples``; samples already recorded (a replayed chunk) are skipped and
        counted in ``repeated_samples``.
        """
        x = finite_vector(x, "database x")
        y = finite_vector(y, "database y", length=x.shape[0])
        first = int(first_sample_index)
        n_k = self.database_size
        done: list[Database] = []
        if self._next_record is not None and first < self._next_record:
            # Replayed history (transient_local to a late reader): keep only what is new.
            skip = self._next_record - first
            self.repeated_samples += min(skip, x.shape[0])
            if skip >= x.shape[0]:
                return done
            x, y, first = x[skip:], y[skip:], self._next_record
        elif self._next_record is not None and first != self._next_record:
            self._db_fill = 0                       # a gap: no database spans it
        i = 0
        while i < x.shape[0]:
            k = first + i
            if self._db_fill == 0 and k % n_k:      # wait for the next database boundary
                take = min(n_k - k % n_k, x.shape[0] - i)
                self.unaligned_samples += take
                i += take
                continue
            take = min(n_k - self._db_fill, x.shape[0] - i)
            self._db_x[self._db_fill:self._db_fill + take] = x[i:i + take]
            self._db_y[self._db_fill:self._db_fill + take] = y[i:i + take]
            self._db_fill += take
            i += take
            if self._db_fill == n_k:
                db_first = first + i - n_k
                index = db_first // n_k
                done.append(Database(index, db_first, self._db_x.copy(), self._db_y.copy(),
                                     self._boundary_states.pop(index, None)))
                self._db_fill = 0
        self._next_record = first + x.shape[0]
        return done
