# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The identifier on its streams (databases in, weights out), without ROS.

:class:`~piezo_hysteresis.identification.identifier.RecursiveIdentifier` is the maths (A_i,
b_i, the window, the QP, the gate); this class is what an identifier must do with a
stream of databases: use a database once (its topic replays history to a restarted
reader), refuse one of another sample time or that cannot be read, say which answers go
out (weights solved, or held back by the gate: published so the decision is on the topic)
and which do not (a failed solve: the weights in effect stay), and keep the newest weights
in ``weights_file``. The ROS node converts messages, publishes what this returns and logs
what it reports.
"""
from __future__ import annotations

import os
import pathlib
from typing import Callable

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.identification.identifier import IdentificationResult, RecursiveIdentifier
from piezo_hysteresis.identification.qp import GATED
from piezo_hysteresis.log import Log, no_log
from piezo_hysteresis.runtime.compensator import Database
from piezo_hysteresis.runtime.weights_file import save_weights


class IdentifierStreams:
    """One axis' identifier on its database stream.

    Parameters
    ----------
    core : RecursiveIdentifier
    weights_file : str
        Where the newest weights are written ("" = nowhere); its folder is made, and must be
        writable (a :class:`ModelError` otherwise).
    save_every : int
        Published weight sets between two writes (0: only on :meth:`save`).
    source : str
        What the weights file says made them.
    log : Log, optional
    """

    def __init__(self, core: RecursiveIdentifier, *, weights_file: str, save_every: int, source: str = "",
                 log: Log | None = None):
        self.core = core
        self.weights_file, self.save_every, self.source = weights_file, int(save_every), source
        self.log = log or no_log
        if weights_file:
            folder = pathlib.Path(weights_file).resolve().parent
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise ModelError(f"weights_file {weights_file!r}: {exc}") from exc
            if not os.access(folder, os.W_OK):
                raise ModelError(f"weights_file {weights_file!r}: {folder} is not writable")
        self.last_database: int | None = None      # the newest database index used
        self.last_result: IdentificationResult | None = None
        self.last_problem = ""
        self.published = self.gated = self.failures = self.rejected = self.replayed = 0
        self._saved_database: int | None = None

    @classmethod
    def from_params(cls, core: RecursiveIdentifier, params: dict, source: str = "", log: Log | None = None
                    ) -> "IdentifierStreams":
        """From parameter values named as the identifier node's."""
        return cls(core, weights_file=params["weights_file"], save_every=params["save_every"], source=source,
                   log=log)

    def database(self, index: int, read: Callable[[], Database], sample_time: float) -> IdentificationResult | None:
        """The answer to database ``index`` (``read()`` gives it, or raises :class:`ModelError`):
        the result to publish (weights solved, or a candidate held back by the gate), or None
        (a replay, a database refused, a failed solve; each counted, and logged with its reason).
        """
        index = int(index)
        if self.last_database is not None and index <= self.last_database:
            self.replayed += 1
            return None                  # replayed history (transient_local) of a database already used
        self.last_database = index
        expected = self.core.structure.sample_time
        try:
            database = read()
            if not abs(sample_time - expected) <= 1e-12 * expected:
                raise ModelError(f"sample time {sample_time} s differs from the model's {expected} s")
            result = self.core.add_database(database.x, database.y, database.first_sample_index,
                                            database.initial_state)
        except ModelError as exc:
            self.rejected += 1
            self.last_problem = f"database {index} rejected: {exc}"
            self.log("warning", "", self.last_problem)
            return None
        self.last_result = result
        if result.status == GATED:       # published with status gated: the decision is on the topic
            self.gated += 1
            self.log("info", "", f"database {index}: candidate {result.message}")
            return result
        if not result.ok:
            self.failures += 1
            self.last_problem = f"database {index}: {result.status}: {result.message}"
            self.log("warning", "", f"no new weights: {self.last_problem}")
            return None
        self.published += 1
        if self.weights_file and self.save_every and self.published % self.save_every == 0:
            self.save()
        self.log("info", "", f"database {index}: weights published (window {result.window_size}, "
                 f"cost {result.cost:.3g} V^2, {result.iterations} iterations, {result.solve_time * 1e3:.2f} ms)"
                 + (f"; {result.message}" if result.message else ""))
        return result

    def save(self) -> None:
        """Write the newest weights to ``weights_file`` (atomically; a failure is logged, not raised)."""
        w = self.core.weights_
        if not self.weights_file or w is None or self._saved_database == self.last_database:
            return
        try:
            save_weights(self.weights_file, w, {"source": self.source, "database_index": self.last_database,
                                                "window_size": self.last_result.window_size})
            self._saved_database = self.last_database
        except OSError as exc:
            self.log("error", "save", f"weights_file {self.weights_file}: {exc}")

    # diagnostics ---------------------------------------------------------------------
    @property
    def healthy(self) -> bool:
        r = self.last_result
        return (r is None or r.ok or r.status == GATED) and not self.rejected

    def counters(self) -> dict:
        """The counts /diagnostics shows, by name."""
        r = self.last_result
        return {
            "databases": self.core.n_databases_, "weights_published": self.published,
            "failed_solves": self.failures, "rejected_databases": self.rejected, "replayed_databases": self.replayed,
            "last_problem": self.last_problem,
            "last_solve_time_ms": "" if r is None else f"{r.solve_time * 1e3:.3f}",
            "last_cost": "" if r is None else f"{r.cost:.6g}",
            "last_iterations": "" if r is None else r.iterations,
            "gated": self.gated, "last_gate": "" if r is None else r.gate.verdict,
            "last_gate_costs": "" if r is None else f"{r.gate.candidate_cost:.4g} / {r.gate.in_effect_cost:.4g}",
            "last_polished": "" if r is None else r.polished,
            "last_window_rank": "" if r is None else f"{r.window.rank}/{self.core.structure.n_parameters}",
            "last_excited_input": "" if r is None else f"{r.window.input_min:.4g} .. {r.window.input_max:.4g} V",
        }
