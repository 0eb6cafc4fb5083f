# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The commands a compensator sent, by sample index: what pairs each measurement with its x.

The stage answers command chunks in order, but late and in other chunks; a database needs
(x(k), y(k)) for the same k. A restarted stage or compensator adds measurements that answer
commands this node never sent (history replayed by transient_local): they must go into no
database.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError

#: Why :meth:`CommandHistory.pair` refused a measurement.
UNPAIRED = "no command on record"
FOREIGN = "predates this node's command for it"


class CommandHistory:
    """The last ``size`` commands (a ring by sample index) and the time each was sent.

    Parameters
    ----------
    size : int
        Samples kept: measurements later than this many samples cannot be paired.
    tolerance_ns : int
        A measurement stamped more than this before the command for its samples was sent
        answers another command (a predecessor's); allows for clock offsets between hosts.
    """

    def __init__(self, size: int, tolerance_ns: int):
        if int(size) < 1 or int(tolerance_ns) < 0:
            raise ModelError(f"command history of {size} samples with tolerance {tolerance_ns} ns")
        self.values = np.zeros(int(size))
        self.sent_ns = np.zeros(int(size), dtype=np.int64)
        self.tolerance_ns = int(tolerance_ns)
        self.unpaired = 0           # measurements of samples not (or no longer) on record
        self.foreign = 0            # measurements answering another node's commands

    @property
    def size(self) -> int:
        return self.values.shape[0]

    def _positions(self, first: int, count: int) -> np.ndarray:
        """Ring positions of samples first .. first + count - 1 (any non-negative index)."""
        return (first % self.size + np.arange(count)) % self.size

    def store(self, first: int, x: np.ndarray, sent_ns: int) -> None:
        """Record commands ``x`` (shape (n,)) for samples first .. first + n - 1, sent at ``sent_ns``."""
        ring = self._positions(int(first), x.shape[0])
        self.values[ring] = x
        self.sent_ns[ring] = int(sent_ns)

    def commands(self, first: int, count: int, next_command: int) -> np.ndarray | None:
        """The commands sent for samples first .. first + count - 1, shape (count,); None if not all on record.

        ``next_command`` is the sample this node commands next (later ones have no command yet).
        """
        first, count = int(first), int(count)
        if count < 0 or first < max(0, next_command - self.size) or first + count > next_command:
            return None
        return self.values[self._positions(first, count)].copy()

    def pair(self, first: int, count: int, next_command: int, measured_ns: int) -> tuple[np.ndarray | None, str]:
        """The commands for a measurement of samples first .. first + count - 1, or why there are none.

        Parameters
        ----------
        next_command : int
            The sample this node commands next: later samples have no command yet.
        measured_ns : int
            The measurement's stamp; 0 = unset (not checked).

        Returns
        -------
        (x, "") with x of shape (count,), or (None, UNPAIRED | FOREIGN), counted.
        """
        first, count = int(first), int(count)
        if first + count > next_command or first < next_command - self.size:
            self.unpaired += 1
            return None, UNPAIRED
        ring = self._positions(first, count)
        if measured_ns and int(np.max(self.sent_ns[ring])) - int(measured_ns) > self.tolerance_ns:
            self.foreign += 1
            return None, FOREIGN
        return self.values[ring], ""
