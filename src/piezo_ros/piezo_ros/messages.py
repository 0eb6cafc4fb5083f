# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Conversion between core objects and piezo_msgs messages, without importing rclpy.

The functions fill or read any object with the message's field names (a generated
``piezo_msgs.msg.Weights``, or a ``types.SimpleNamespace`` in tests), so the core
stays ROS-free and the nodes stay thin.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.identification.identifier import IdentificationResult
from piezo_hysteresis.identification.qp import Status
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.weights import MPIWeights
from piezo_hysteresis.runtime.compensator import Database



def _floats(values) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def structure_to_msg(structure: ModelStructure, msg) -> None:
    msg.sample_time = float(structure.sample_time)
    msg.output_unit = structure.output_unit
    msg.input_min, msg.input_max = (float(v) for v in structure.input_range)
    msg.output_min, msg.output_max = (float(v) for v in structure.output_range)
    msg.has_offset = bool(structure.offset)
    msg.play_thresholds = _floats(structure.play_thresholds)
    msg.superposition_thresholds = _floats(structure.superposition_thresholds)
    msg.creep_thresholds = _floats(structure.creep_thresholds)
    msg.creep_eigenvalues = _floats(structure.creep_eigenvalues)


def structure_from_msg(msg) -> ModelStructure:
    return ModelStructure(
        play_thresholds=np.asarray(msg.play_thresholds, dtype=np.float64),
        superposition_thresholds=np.asarray(msg.superposition_thresholds, dtype=np.float64),
        creep_thresholds=np.asarray(msg.creep_thresholds, dtype=np.float64),
        creep_eigenvalues=np.asarray(msg.creep_eigenvalues, dtype=np.float64),
        sample_time=float(msg.sample_time),
        output_unit=str(msg.output_unit),
        input_range=(float(msg.input_min), float(msg.input_max)),
        output_range=(float(msg.output_min), float(msg.output_max)),
        offset=bool(msg.has_offset),
    )


def result_to_weights_msg(result: IdentificationResult, structure: ModelStructure, msg, axis: str):
    """Fill a Weights message from an identification result (weights empty when it failed)."""
    structure_to_msg(structure, msg)
    msg.axis = axis
    msg.database_index = int(result.database_index)
    msg.window_size = int(result.window_size)
    w = result.weights
    msg.play_weights = _floats(w.play) if w is not None else []
    msg.superposition_weights = _floats(w.superposition) if w is not None else []
    msg.creep_weights = _floats(w.creep) if w is not None else []
    msg.offset_weight = float(w.offset) if w is not None else 0.0
    msg.status = int(Status(result.status))       # the enum's values are the message's codes
    msg.status_message = result.message
    msg.cost = float(result.cost) if np.isfinite(result.cost) else 0.0
    msg.solve_time = float(result.solve_time)
    msg.polished = bool(result.polished)
    msg.active_constraints = max(0, int(result.active_constraints))
    r = result.window
    msg.window_rank = int(r.rank)
    msg.window_condition = float(r.condition)
    msg.excited_input_min, msg.excited_input_max = float(r.input_min), float(r.input_max)
    g = result.gate
    msg.gate = g.verdict
    msg.gate_candidate_cost, msg.gate_in_effect_cost = float(g.candidate_cost), float(g.in_effect_cost)
    msg.gate_databases = int(g.databases)
    return msg


def weights_from_msg(msg) -> MPIWeights:
    """Weights and their structure from a Weights message; :class:`ModelError` if unusable.

    Checks the status, the structure (increasing thresholds, ...), lengths and finiteness;
    Kuhnen's constraints are left to the receiver (:meth:`MPIWeights.violations`).
    """
    if int(msg.status) != Status.SOLVED:
        raise ModelError(f"weights message has status {int(msg.status)} ({msg.status_message or 'no reason given'})")
    structure = structure_from_msg(msg)
    return MPIWeights(structure, np.asarray(msg.play_weights, dtype=np.float64),
                      np.asarray(msg.superposition_weights, dtype=np.float64),
                      np.asarray(msg.creep_weights, dtype=np.float64), float(msg.offset_weight))


def database_to_msg(database: Database, msg, axis: str, sample_time: float, output_unit: str):
    msg.axis = axis
    msg.database_index = int(database.index)
    msg.first_sample_index = int(database.first_sample_index)
    msg.sample_time = float(sample_time)
    msg.output_unit = output_unit
    msg.x = _floats(database.x)
    msg.y = _floats(database.y)
    state = database.initial_state
    msg.initial_play_state = _floats(state.play) if state is not None else []
    msg.initial_creep_state = _floats(state.creep.reshape(-1)) if state is not None else []
    return msg


def database_from_msg(msg, structure: ModelStructure | None = None) -> Database:
    """The database of a message; its initial operator state is read (and checked) when
    ``structure`` is given and the message carries one.
    """
    x = np.asarray(msg.x, dtype=np.float64)
    y = np.asarray(msg.y, dtype=np.float64)
    if x.shape != y.shape:
        raise ModelError(f"database {msg.database_index}: x has {x.size} samples, y has {y.size}")
    state = None
    play, creep = np.asarray(msg.initial_play_state, dtype=np.float64), np.asarray(msg.initial_creep_state,
                                                                                  dtype=np.float64)
    if structure is not None and (play.size or creep.size):
        s = structure
        if play.size != s.n_play or creep.size != s.n_creep * s.n_eigenvalues:
            raise ModelError(f"database {msg.database_index}: initial state has {play.size} play and {creep.size} "
                             f"creep values, the model structure {s.n_play} and {s.n_creep * s.n_eigenvalues}")
        state = OperatorState(play, creep.reshape(s.n_creep, s.n_eigenvalues)).check(s)
    return Database(int(msg.database_index), int(msg.first_sample_index), x, y, state)


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (0 for an unset stamp)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def chunk_to_msg(msg, axis: str, first_sample_index: int, values, sample_time: float, final: bool = False,
                 preview=()):
    """Fill a SampleChunk message (``preview``: the samples after it, desired chunks only)."""
    msg.axis = axis
    msg.first_sample_index = int(first_sample_index)
    msg.sample_time = float(sample_time)
    msg.values = _floats(values)
    msg.final = bool(final)
    if len(preview):
        msg.preview = _floats(preview)
    return msg


def chunk_values(msg) -> np.ndarray:
    """The samples of a SampleChunk as float64 (may contain non-finite values: callers decide)."""
    return np.asarray(msg.values, dtype=np.float64)
