# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator's handover record: a memory-mapped file that outlives a crash.

A compensator killed mid-run leaves the stage holding its last input, and the stage's
hysteresis memory lives on in the play and creep operators. The forward operator state
(:class:`~piezo_hysteresis.model.state.OperatorState`) depends on the command history alone, so
the compensator writes it, with the last command, the sample index and the weights in
effect, after every command chunk. Writes go into a ``MAP_SHARED`` mapping: what a killed
process wrote stays in the kernel's page cache and reaches the file, and no write costs a
system call. Two slots alternate and a header field names the complete one, so a kill in
the middle of a write leaves the previous record intact. A clean shutdown marks the file
closed: only a compensator that died leaves a record to resume from.

Not a substitute for DDS durability (the predecessor's publishers die with it): it is
what makes a restart independent of whether DDS hands the new process the planner's
history, which Fast DDS does not always do for late-joining readers
(eProsima/Fast-DDS#3822).
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
import time
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.weights import MPIWeights

MAGIC = b"PIEZOCK3"     # 2: the operating range and the offset weight joined the record; 3: the last chunk
#: The longest command chunk a record keeps (the planner's largest chunk_size) [samples].
LAST_CHUNK_MAX = 10_000


HEADER = np.dtype([("magic", "S8"), ("axis", "S8"), ("n_play", "<u4"), ("n_superposition", "<u4"),
                   ("n_creep", "<u4"), ("n_eigenvalues", "<u4"), ("active", "<u4"), ("closed", "<u4")])


def _dtype(structure: ModelStructure) -> np.dtype:
    s = structure
    # The structure itself, so a reader checks it with ModelStructure.mismatch like weights.
    stored = np.dtype([("play_thresholds", "<f8", (s.n_play,)),
                       ("superposition_thresholds", "<f8", (s.n_superposition,)),
                       ("creep_thresholds", "<f8", (s.n_creep,)), ("creep_eigenvalues", "<f8", (s.n_eigenvalues,)),
                       ("sample_time", "<f8"), ("input_range", "<f8", (2,)), ("output_range", "<f8", (2,)),
                       ("offset", "<u4"), ("output_unit", "S16")])
    slot = np.dtype([("next_sample_index", "<u8"), ("last_command", "<f8"), ("written_ns", "<i8"),
                     ("weights_database", "<i8"), ("has_weights", "<u4"), ("play_state", "<f8", (s.n_play,)),
                     ("creep_state", "<f8", (s.n_creep, s.n_eigenvalues)),
                     ("play_weights", "<f8", (s.n_play,)), ("superposition_weights", "<f8", (s.n_superposition,)),
                     ("creep_weights", "<f8", (s.n_creep,)), ("offset_weight", "<f8"),
                     ("last_chunk_first", "<u8"), ("last_chunk_count", "<u4"),
                     ("last_chunk", "<f8", (LAST_CHUNK_MAX,))])
    return np.dtype([("header", HEADER), ("structure", stored), ("slots", slot, (2,))])


@dataclass(frozen=True)
class Handover:
    """What a predecessor left: it had commanded samples up to ``next_sample_index - 1``."""

    next_sample_index: int
    last_command: float
    state: OperatorState
    weights: MPIWeights | None      # the weights in effect (None: still the nominal gain)
    weights_database: int           # the database they were identified on; -2 from a weights file, -1 with None
    age_s: float                    # wall seconds since the record was written
    #: The record written one chunk earlier (None: none). The compensator writes a record
    #: before it publishes the chunk, and the chunk may never leave a process killed in
    #: between (or before the middleware sent it); the stage's report of the input it holds
    #: tells which of the two records is the stage's.
    previous: "Handover | None" = None
    #: That last chunk: its first sample index and its commands [V] (None: not recorded).
    last_chunk_first: int = 0
    last_chunk: np.ndarray | None = None


class HandoverWriter:
    """Writes a :class:`Handover` record after every command chunk (a few microseconds).

    Creating the writer replaces any record at ``path`` (read it first with
    :func:`read_handover`).
    """

    _ARRAYS = ("play_state", "creep_state", "play_weights", "superposition_weights", "creep_weights", "last_chunk")
    _SCALARS = ("next_sample_index", "last_command", "written_ns", "weights_database", "has_weights",
                "offset_weight", "last_chunk_first", "last_chunk_count")

    def __init__(self, path: str | os.PathLike, structure: ModelStructure, axis: str):
        self.path = pathlib.Path(path)
        self.structure = structure
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._map = np.memmap(self.path, dtype=_dtype(structure), mode="w+", shape=(1,))
        h = self._map["header"]
        h["magic"], h["axis"] = MAGIC, axis.encode()
        h["n_play"], h["n_superposition"] = structure.n_play, structure.n_superposition
        h["n_creep"], h["n_eigenvalues"] = structure.n_creep, structure.n_eigenvalues
        h["active"], h["closed"] = 0, 1            # no complete record yet
        stored = self._map["structure"]
        for name in ("play_thresholds", "superposition_thresholds", "creep_thresholds", "creep_eigenvalues",
                     "sample_time", "input_range", "output_range", "offset"):
            stored[name] = getattr(structure, name)
        stored["output_unit"] = structure.output_unit.encode()[:16]
        self._active, self._closed = h["active"], h["closed"]      # views, shape (1,)
        slots = self._map["slots"]
        # Views of every field of each slot, made once: a write is then a few array copies.
        self._views = [{**{name: slots[name][0, i] for name in self._ARRAYS},
                        **{name: slots[name][0, i:i + 1] for name in self._SCALARS}} for i in (0, 1)]
        self._slot_weights = [None, None]           # the weights each slot holds (written when they change)
        self._target = 0                            # slot the next write goes to
        self._map.flush()

    def write(self, next_sample_index: int, last_command: float, state: OperatorState,
              weights: MPIWeights | None, weights_database: int, chunk: np.ndarray | None = None) -> None:
        """The record after the command chunk ``chunk`` (samples ``chunk_first`` ..
        ``next_sample_index - 1``, about to be published; its last LAST_CHUNK_MAX samples kept).
        """
        target = self._target
        v = self._views[target]
        v["next_sample_index"][0] = next_sample_index
        kept = np.zeros(0) if chunk is None else np.asarray(chunk, dtype=np.float64)[-LAST_CHUNK_MAX:]
        v["last_chunk"][:kept.shape[0]] = kept
        v["last_chunk_count"][0] = kept.shape[0]
        v["last_chunk_first"][0] = next_sample_index - kept.shape[0]
        v["last_command"][0] = last_command
        v["written_ns"][0] = time.time_ns()
        v["play_state"][...] = state.play
        v["creep_state"][...] = state.creep
        label = weights_database if weights is not None else -1
        v["has_weights"][0] = weights is not None
        if weights is not None and self._slot_weights[target] is not weights:
            v["play_weights"][...] = weights.play
            v["superposition_weights"][...] = weights.superposition
            v["creep_weights"][...] = weights.creep
            v["offset_weight"][0] = weights.offset
            self._slot_weights[target] = weights
        v["weights_database"][0] = label
        # The slot is complete before the header points at it (one process, program order).
        self._active[0] = target
        self._closed[0] = 0
        self._target = 1 - target

    def close(self) -> None:
        """Mark the record as ended cleanly (nothing to resume) and unmap it."""
        if self._map is None:
            return
        self._closed[0] = 1
        self._map.flush()
        self._map = self._views = None


def read_handover(path: str | os.PathLike, structure: ModelStructure, axis: str,
                  max_age_s: float) -> tuple[Handover | None, str]:
    """The record at ``path`` if a predecessor on this axis and structure died less than
    ``max_age_s`` ago; otherwise None. The string says why (for the log).

    Never raises for a bad file: a missing, foreign, truncated or stale record means a
    start without handover.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        return None, f"no handover record at {path}"
    raw = path.read_bytes()
    if len(raw) < HEADER.itemsize:
        return None, f"{path} is {len(raw)} bytes: not a handover record"
    h = np.frombuffer(raw[:HEADER.itemsize], dtype=HEADER)[0]
    if bytes(h["magic"]) != MAGIC:
        return None, f"{path} is not a handover record"
    if bytes(h["axis"]).decode(errors="replace") != axis:
        return None, f"{path} belongs to axis {bytes(h['axis']).decode(errors='replace')!r}, not {axis!r}"
    sizes = (int(h["n_play"]), int(h["n_superposition"]), int(h["n_creep"]), int(h["n_eigenvalues"]))
    if sizes != (structure.n_play, structure.n_superposition, structure.n_creep, structure.n_eigenvalues):
        return None, f"{path} was written for another model structure (sizes {sizes})"
    dtype = _dtype(structure)
    if len(raw) != dtype.itemsize:
        return None, f"{path} is {len(raw)} bytes, a record of this model structure is {dtype.itemsize}"
    record = np.frombuffer(raw, dtype=dtype)[0]
    stored = record["structure"]
    try:
        problem = ModelStructure(*(np.array(stored[name]) for name in (
            "play_thresholds", "superposition_thresholds", "creep_thresholds", "creep_eigenvalues")),
            float(stored["sample_time"]), bytes(stored["output_unit"]).decode(errors="replace"),
            tuple(stored["input_range"]), tuple(stored["output_range"]),
            bool(stored["offset"])).mismatch(structure, rtol=0.0)
    except ModelError as exc:
        problem = str(exc)
    if problem is not None:
        return None, f"{path} was written for another model structure: {problem}"
    if h["closed"]:
        return None, f"{path}: the previous compensator ended cleanly"
    active = int(h["active"]) & 1
    latest, why = _slot(record["slots"][active], structure, path)
    if latest is None:
        return None, why
    age = latest.age_s
    if not 0.0 <= age <= max_age_s:
        return None, f"{path} was written {age:.1f} s ago (resume only within {max_age_s} s)"
    # Slots alternate, so the other one holds the write before (if there was one).
    previous, _ = _slot(record["slots"][1 - active], structure, path)
    if previous is not None and previous.next_sample_index >= latest.next_sample_index:
        previous = None
    return dataclasses.replace(latest, previous=previous), "resumed"


def record_for_stage(found: Handover, stage_next_sample: int, held_input: float) -> tuple[Handover, str] | None:
    """The record to resume from, given the stage's report of where it stopped.

    The stage reports (``<axis>/held_input``) the last sample it was commanded and the input
    it holds. The record matching ``stage_next_sample`` is taken (the newest, or the one
    before it if the predecessor's last chunk never reached the stage). A report older than
    both records is an earlier stop's (latched): None, wait for this one's. A report no
    record matches: the newest record, holding the stage's input. Returns the record and a
    note for the log.
    """
    records = [r for r in (found, found.previous) if r is not None]
    for record in records:
        if record.next_sample_index == stage_next_sample:
            return record, ("" if record is found else f"; its last chunk ({stage_next_sample}.."
                            f"{found.next_sample_index - 1}) never reached the stage")
    if stage_next_sample < records[-1].next_sample_index:
        return None
    return (dataclasses.replace(found, last_command=float(held_input)),
            f"; the stage reports it was commanded up to {stage_next_sample - 1}, which no record matches: "
            "resuming from the newest record with the input the stage holds")


def _slot(slot, structure: ModelStructure, path: pathlib.Path) -> tuple[Handover | None, str]:
    """One slot as a :class:`Handover` (None and why if it was never written or is unusable)."""
    if int(slot["written_ns"]) == 0:
        return None, f"{path}: no record written"
    age = (time.time_ns() - int(slot["written_ns"])) * 1e-9
    try:
        state = OperatorState(np.array(slot["play_state"]), np.array(slot["creep_state"])).check(structure)
        weights = None
        if int(slot["has_weights"]):
            weights = MPIWeights(structure, np.array(slot["play_weights"]),
                                 np.array(slot["superposition_weights"]), np.array(slot["creep_weights"]),
                                 float(slot["offset_weight"]))
    except (ModelError, ValueError) as exc:
        return None, f"{path}: unusable record ({exc})"
    last = float(slot["last_command"])
    if not np.isfinite(last):
        return None, f"{path}: unusable record (last command {last})"
    count = int(slot["last_chunk_count"])
    chunk = np.array(slot["last_chunk"][:count]) if 0 < count <= LAST_CHUNK_MAX else None
    if chunk is not None and not np.all(np.isfinite(chunk)):
        chunk = None
    return Handover(int(slot["next_sample_index"]), last, state, weights,
                    int(slot["weights_database"]) if weights is not None else -1, age,
                    last_chunk_first=int(slot["last_chunk_first"]), last_chunk=chunk), "resumed"


class Takeover:
    """A restarted compensator deciding where to resume: its predecessor's record and the stage's report.

    The record is rewritten before every chunk is published, so a SIGKILL before the
    middleware sent that chunk leaves it one chunk ahead of the stage (never behind). The
    stage reports the input it holds when commands stop (``<axis>/held_input``), and the
    record keeps the write before the last: the first command waits, at most ``wait_s``,
    for that report and resumes from the record that matches it (:func:`record_for_stage`);
    without a report it trusts the record as written.
    """

    def __init__(self, found: Handover, wait_s: float, now_s: float):
        self.found, self.wait_s, self.deadline = found, float(wait_s), float(now_s) + float(wait_s)
        self.decided = False

    def stage_reported(self, last_commanded: int, held_input: float) -> tuple[Handover, str] | None:
        """The record to resume from given the stage's report, or None (a latched report of an earlier stop)."""
        if self.decided:
            return None
        choice = record_for_stage(self.found, int(last_commanded) + 1, float(held_input))
        self.decided = choice is not None
        return choice

    def expired(self, now_s: float) -> tuple[Handover, str] | None:
        """The record as written once the wait is over (None before, or when already decided).

        Without the stage's report nothing says whether the record's last chunk left the
        predecessor: the successor sends it again (``Handover.last_chunk``, the same samples and
        commands). A stage that had it takes it for a repeat; one that had not simulates it, and
        both end where the record says.
        """
        if self.decided or now_s < self.deadline:
            return None
        self.decided = True
        return self.found, (f"; the stage did not report the input it holds within {self.wait_s:g} s: "
                            "trusting the record, its last chunk sent again")
