# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""When the planner's chunks are due: the wall clock times a rate factor, whole chunks, and
never further ahead of the compensator than the streams can hold.

Timers on these machines drop missed periods (gaps of 10-28 ms were seen), so nothing here
assumes one chunk per tick: every call returns every chunk due by the clock and not yet sent.

**The lead.** The sample streams keep ``qos.STREAM_DEPTH`` chunks (reliable, keep-last): a
reader further behind than that loses the oldest ones. Faster than real time the loop is a
simulation that waits for the identifier's weights, and beside a second test run on two
cores it ran slower than its rate factor: the planner published every sample in 12 s, the
compensator was 10 000 samples (1000 chunks) behind and lost 12 of them (CI, 2026-12-20).
So the planner stops ``max_lead`` samples ahead of the next sample the compensator reported
it will command, and goes on from there with its clock re-anchored: the trajectory is
delayed, nothing is lost. Real time on a stage that keeps up, the bound is never reached.
"""
from __future__ import annotations

import math


class Pacer:
    """The chunks of a stream of ``total`` samples due at wall time ``now``.

    Parameters
    ----------
    sample_time : float
        T_s [s].
    rate_factor : float
        Simulated seconds per wall second.
    chunk_size : int
        Samples per chunk; only the last chunk may be shorter.
    total : float
        Samples in the run (``math.inf``: endless).
    max_lead : int
        Most samples published past the consumer's reported next sample; 0 = no bound.
    """

    def __init__(self, sample_time: float, rate_factor: float, chunk_size: int, total: float, max_lead: int = 0):
        if sample_time <= 0 or rate_factor <= 0 or chunk_size < 1 or max_lead < 0:
            raise ValueError("pacing needs sample_time > 0, rate_factor > 0, chunk_size >= 1 and max_lead >= 0")
        if 0 < max_lead < chunk_size:
            raise ValueError(f"max_lead ({max_lead} samples) must hold at least one chunk ({chunk_size})")
        self.sample_time, self.rate_factor = float(sample_time), float(rate_factor)
        self.chunk_size, self.total, self.max_lead = int(chunk_size), total, int(max_lead)
        self.next_index = 0
        self.consumer_next: int | None = None     # the consumer's next sample (None: not heard)
        self.consumer_active = True
        self.held_back = 0                        # calls on which the lead bound stopped publishing
        self._t_start: float | None = None

    @property
    def started(self) -> bool:
        return self._t_start is not None

    @property
    def done(self) -> bool:
        return self.next_index >= self.total

    def start(self, now: float, first: int = 0) -> None:
        """Begin at sample ``first`` (a resumed run), due at ``now`` [s]."""
        self.next_index = int(first)
        self._anchor(now)

    def consumer_at(self, next_sample: int, active: bool = True) -> None:
        """The consumer will command ``next_sample`` next (its reports only move forward); an
        inactive one (paused on purpose) holds nothing back until it reports active again.
        """
        self.consumer_next = max(self.consumer_next or 0, int(next_sample))
        self.consumer_active = bool(active)

    def lead_limit(self) -> float:
        """The first sample that may not be published yet because of the lead bound (inf: none)."""
        if not self.max_lead or self.consumer_next is None or not self.consumer_active:
            return math.inf
        return self.consumer_next + self.max_lead

    def due(self, now: float) -> list[tuple[int, int, bool]]:
        """The chunks to publish now, as (first, count, final), oldest first."""
        if self._t_start is None or self.done:
            return []
        due = min(int((now - self._t_start) * self.rate_factor / self.sample_time) + 1, self.total)
        limit = self.lead_limit()
        chunks = []
        while self.next_index < due:
            count = int(min(self.chunk_size, self.total - self.next_index))
            if self.next_index + count > due and self.next_index + count < self.total:
                break                      # whole chunks only, except the last one
            if self.next_index + count > limit:
                self.held_back += 1
                self._anchor(now)          # go on from here when the consumer has caught up
                break
            final = self.next_index + count >= self.total
            chunks.append((self.next_index, count, final))
            self.next_index += count
        return chunks

    def _anchor(self, now: float) -> None:
        # The clock is anchored so that the sample due now is next_index.
        self._t_start = now - self.next_index * self.sample_time / self.rate_factor
