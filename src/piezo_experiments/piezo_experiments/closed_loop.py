# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The paper's loop (Fig. 1, Fig. 3) offline: planner -> compensator -> stage -> databases -> identifier.

It drives the very core objects the ROS nodes own (FeedforwardCompensator,
RecursiveIdentifier, AxisPlant), database by database, much faster than real time.
New weights take effect ``weights_delay`` samples after the end of the database that
produced them, as in the compensator node, so offline and ROS runs match sample for sample.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis import RecursiveIdentifier, nrmse
from piezo_hysteresis.identification.identifier import IdentificationResult
from piezo_hysteresis.identification.qp import GATED
from piezo_hysteresis.metrics import nrmse_per_block
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.sim.stage import AxisPlant


@dataclass
class LoopRecord:
    """Everything a run produced, sample by sample and database by database."""

    y_desired: np.ndarray
    x: np.ndarray
    y: np.ndarray
    database_size: int
    results: list[IdentificationResult] = field(default_factory=list)

    def nrmse(self, start_database: int = 0) -> float:
        """Tracking NRMSE (Eq. 10) from the start of database ``start_database`` on."""
        k0 = start_database * self.database_size
        return nrmse(self.y_desired[k0:], self.y[k0:])

    def nrmse_per_database(self) -> np.ndarray:
        return nrmse_per_block(self.y_desired, self.y, self.database_size)


def run_closed_loop(y_desired: np.ndarray, plant: AxisPlant, compensator: FeedforwardCompensator,
                    identifier: RecursiveIdentifier | None, progress=None, weights_delay: int = 100) -> LoopRecord:
    """Track ``y_desired`` (shape (N,)) with online re-identification; ``identifier=None`` = uncompensated.

    Parameters
    ----------
    weights_delay : int
        Samples after the end of a database at which its weights take effect (the
        compensator node's ``weights_delay``; the ROS loop uses the same rule).
    progress : callable, optional
        Called with the number of samples done after each database (e.g. a tqdm update).
    """
    n_k = compensator.database_size
    x_all = np.empty_like(y_desired)
    y_all = np.empty_like(y_desired)
    record = LoopRecord(y_desired, x_all, y_all, n_k)
    for k0 in range(0, y_desired.shape[0], n_k):
        chunk = y_desired[k0:k0 + n_k]
        x = compensator.command(chunk)
        _, y = plant.run(x)
        x_all[k0:k0 + x.shape[0]] = x
        y_all[k0:k0 + x.shape[0]] = y
        for database in compensator.record(k0, x, y):
            if identifier is None:
                continue
            result = identifier.add_database(database.x, database.y, database.first_sample_index,
                                             database.initial_state)
            record.results.append(result)
            if result.ok:
                reason = compensator.offer_weights(
                    result.weights, compensator.weights_take_effect(database.index, weights_delay))
                if reason:
                    raise RuntimeError(f"identified weights were refused by the compensator: {reason}")
        if progress is not None:
            progress(x.shape[0])
    return record


def run_streams_loop(y_desired: np.ndarray, plant: AxisPlant, streams, identifier: RecursiveIdentifier | None,
                     chunk: int) -> LoopRecord:
    """Track ``y_desired`` through a :class:`~piezo_hysteresis.runtime.compensator_streams.CompensatorStreams`
    (what the compensator node owns: with a dynamics chain, the desired chunks carry their
    preview as the planner's do), ``chunk`` samples at a time; ``identifier=None``: the
    weights stay as they are (uncompensated from the nominal gain, or initial weights).
    """
    n = y_desired.shape[0]
    preview = streams.chain.preview if streams.chain is not None else 0
    x_all, y_all = np.empty(n), np.empty(n)
    record = LoopRecord(y_desired, x_all, y_all, streams.core.database_size)
    for k0 in range(0, n, chunk):
        part = y_desired[k0:k0 + chunk]
        ahead = y_desired[k0 + part.shape[0]:k0 + part.shape[0] + preview]
        ahead = np.concatenate([ahead, np.full(preview - ahead.shape[0], y_desired[-1])])
        u = streams.command(k0, part, 0, ahead)
        _, y = plant.run(u)
        x_all[k0:k0 + u.shape[0]], y_all[k0:k0 + u.shape[0]] = u, y
        for database in streams.measured(k0, y, 0, 0.0):
            if identifier is None:
                continue
            result = identifier.add_database(database.x, database.y, database.first_sample_index,
                                             database.initial_state)
            record.results.append(result)
            gated = result.status == GATED
            streams.weights(database.index, result.weights if result.ok else None, gated=gated,
                            invalid="" if result.ok or gated else (result.message or str(result.status)))
    return record
