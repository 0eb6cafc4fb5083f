# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""When the actuator held its input through samples the compensator commanded.

A stage that restarts (its driver died: the amplifier holds its last input) or misses
command chunks simulates, or on hardware undergoes, samples with the input held, while the
compensator's inverse went on through its own commands. Two facts arrive separately: the
stage's report of the input it held and the last sample it was commanded
(``<axis>/held_input``), and a gap in the measured sample indices where it resumed. This
class pairs them; the compensator then replays its operator state
(:meth:`FeedforwardCompensator.follow_hold`).
"""
from __future__ import annotations


class StageHolds:
    """Pairs held-input reports with gaps in the measured samples (either may come first)."""

    def __init__(self):
        self._report: tuple[int, float] | None = None     # (first held sample K, held input)
        self._gap: tuple[int, int] | None = None          # (first unmeasured sample M, first measured again F)
        self.followed = 0

    def reported(self, last_commanded: int, value: float) -> None:
        """The stage holds ``value``; the last sample it was commanded is ``last_commanded``."""
        self._report = (int(last_commanded) + 1, float(value))

    def measured_gap(self, expected: int, first: int) -> None:
        """Measurements jumped from the expected sample ``expected`` to ``first`` (> expected)."""
        self._gap = (int(expected), int(first))

    def due(self) -> tuple[int, float, int] | None:
        """(held_from, held_input, resumed_at) once a report and a gap belong together, else None.

        They belong together when the hold began inside the gap: M <= K <= F. The stage's
        last chunks before a kill may have been simulated but never measured here, so K can
        lie after M. A report older than the gap (an earlier stop, commands contiguous after
        it) is dropped, and so is a gap older than the report.
        """
        if self._report is None or self._gap is None:
            return None
        (held_from, value), (missing_from, resumed_at) = self._report, self._gap
        if held_from < missing_from:
            self._report = None
            return None
        if held_from > resumed_at:
            self._gap = None
            return None
        self._report = self._gap = None
        self.followed += 1
        return held_from, value, resumed_at
