# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""A learning correction across the periods of a periodic scan (iterative learning control).

What repeats from one period of a scan to the next (the error the models leave: a turnaround
the dynamics round off, hysteresis the weights miss) is learnt on the measured error and
added to the target of the next periods; what does not repeat (sensor noise) averages out.
P-type ILC with a lead and a zero-phase Q filter (Bristow, Tharayil & Alleyne, IEEE Control
Systems 2006)::

    c_{j+1}(k) = Q[ c_j(k) + gain * e_j(k + lead) ],     e_j = y_d - y over period j
    target(k)  = y_d(k) + c(k mod P)

where c_j is the correction period j was *commanded with*, kept per sample when the target is
made: a loop commands ahead of what it measures (a chunk of 100 samples spans five periods of
20), and an update built on the newest correction instead would add the same error once per
period measured before the correction shows (measured: gain 0.5 in chunks of five periods
acted as 2.5 and diverged at 1 kHz and 100 lines/s).

``gain`` in (0, 1] (0.5: half the repeating error a period), ``lead`` the loop's lag in
samples (0 with the dynamics compensated; the delay otherwise), Q a zero-phase Butterworth
low-pass (forward and backward over three periods end to end, the middle one kept) at
``cutoff_hz``: above it nothing is learnt, which keeps the learning stable where the model of
the loop is poor and stops it from feeding noise back. The compensator's limits stay hard:
the correction changes the target only.

A loop whose phase lag the lead does not take up (a delay, a low-pass and a resonance left
uncompensated: measured, the error grew from 0.04 to 1.4 V rms in a second) makes it diverge.
So a period whose error, relative to the spread of y_d in it (a scan ramping in has a small
error because it moves little), exceeds ``divergence`` times that of the first period learnt
from (the error without any correction) ends the learning: the correction goes back to zero
and stays there (``stopped`` says why). Measured, that guard stops it within 4-6 periods, but
the identifier has taken those periods' data by then and tracks worse for the rest of the run
than without learning: learn across lines with the dynamics compensated.
"""
from __future__ import annotations

import math

import numpy as np

from piezo_hysteresis._checks import ModelError


class LineLearning:
    """The learnt correction of one axis.

    Parameters
    ----------
    period : int
        Samples per period of the scan (a raster's fast axis: two lines).
    gain : float
        Learning gain in (0, 1].
    cutoff_hz : float
        Q filter cutoff [Hz], below the Nyquist frequency.
    sample_time : float
        T_s [s].
    lead : int
        Samples the error is taken ahead (the loop's lag), >= 0.
    max_correction : float
        Largest |c| [output unit] (a bound, not a tuning knob: a correction that grows to it
        says the learning diverges, and is counted).
    history : int
        Samples of y_d and of the correction they were commanded with that are kept until
        measured (at least four periods): more than the loop ever commands ahead.
    start : int
        The first sample learnt from (the compensator passes three databases: while the first
        weights come in the error changes from period to period for a reason of its own, and
        a correction learnt against the nominal gain is wrong for the identified model).
    divergence : float
        A period's rms error relative to its y_d's spread above this multiple of the first
        period's (no correction yet) stops the learning and drops the correction.
    """

    def __init__(self, period: int, gain: float, cutoff_hz: float, sample_time: float, lead: int = 0,
                 max_correction: float = math.inf, divergence: float = 3.0, start: int = 0,
                 history: int = 1 << 16):
        if int(period) < 4:
            raise ModelError(f"a learning period needs at least 4 samples, got {period}")
        if not 0 < float(gain) <= 1:
            raise ModelError(f"learning gain must be in (0, 1], got {gain!r}")
        if not 0 < float(cutoff_hz) < 0.5 / float(sample_time):
            raise ModelError(f"learning cutoff must be within (0, {0.5 / sample_time:g}) Hz, got {cutoff_hz!r}")
        if int(lead) < 0 or int(lead) >= int(period):
            raise ModelError(f"learning lead must be within [0, period), got {lead}")
        from scipy import signal
        self.period, self.gain, self.lead = int(period), float(gain), int(lead)
        self.max_correction = float(max_correction)
        self.divergence = float(divergence)
        self.start = int(start)
        self.stopped = ""                           # why the learning ended, or ""
        self.sos = signal.butter(2, float(cutoff_hz) * 2 * float(sample_time), output="sos")
        self.correction = np.zeros(self.period)
        # y_d and the correction it was commanded with, by sample index until measured: a ring
        # (slot k mod its length keeps sample k)
        ring = max(4 * self.period, int(history))
        self._ring_index = np.full(ring, -1, dtype=np.int64)
        self._ring_value = np.zeros(ring)
        self._ring_applied = np.zeros(ring)
        self._error = np.full(self.period, np.nan)  # the period being measured
        self._spread = np.zeros(self.period)        # its y_d
        self._applied = np.zeros(self.period)       # the correction it was commanded with
        self._relative: list[float] = []            # rms error / std of y_d, per period
        self._period_index: int | None = None
        self.periods_learnt = 0
        self.saturated = 0
        self.rms_per_period: list[float] = []       # rms of the error of every period measured in full

    # ------------------------------------------------------------------ commands
    def target(self, first: int, y_desired: np.ndarray) -> np.ndarray:
        """y_d + c for samples first .. first + n - 1 (keeps y_d for the error)."""
        y = np.asarray(y_desired, dtype=np.float64)
        idx = int(first) + np.arange(y.shape[0])
        slot = idx % self._ring_index.shape[0]
        applied = self.correction[idx % self.period]
        self._ring_index[slot], self._ring_value[slot], self._ring_applied[slot] = idx, y, applied
        return y + applied

    def ahead(self, first: int, preview: np.ndarray) -> np.ndarray:
        """The correction added to a preview of samples first .. first + n - 1 (not kept)."""
        p = np.asarray(preview, dtype=np.float64)
        return p + self.correction[(int(first) + np.arange(p.shape[0])) % self.period]

    # ------------------------------------------------------------------ measurements
    def measured(self, first: int, y: np.ndarray) -> None:
        """Measured samples first .. first + n - 1: their error, and a new correction at the end of
        each period measured in full (a period with a gap is skipped).
        """
        y = np.asarray(y, dtype=np.float64)
        idx = int(first) + np.arange(y.shape[0])
        keep = idx >= self.start
        y, idx = y[keep], idx[keep]
        slot = idx % self._ring_index.shape[0]
        known = self._ring_index[slot] == idx
        desired = np.where(known, self._ring_value[slot], np.nan)
        applied = np.where(known, self._ring_applied[slot], np.nan)
        error = desired - y                                   # nan where y_d or y is unknown
        periods = idx // self.period
        for j in np.unique(periods):
            part = periods == j
            if self._period_index != j:
                self._period_index = int(j)
                self._error[:] = np.nan
            phases = idx[part] % self.period
            self._error[phases] = error[part]
            self._spread[phases] = desired[part]
            self._applied[phases] = applied[part]
            if phases[-1] == self.period - 1:
                self._learn()

    def _learn(self) -> None:
        e = self._error
        if not np.all(np.isfinite(e)):
            return
        rms = float(np.sqrt(np.mean(e ** 2)))
        self.rms_per_period.append(rms)
        self._relative.append(rms / max(float(np.std(self._spread)), 1e-300))
        if self.stopped:
            return
        first = self._relative[0]
        if self._relative[-1] > self.divergence * first:
            self.stopped = (f"period {len(self._relative)}: error {self._relative[-1]:.3g} of y_d's spread, "
                            f"> {self.divergence:g} x the {first:.3g} without correction: the learning diverges; "
                            "correction dropped")
            self.correction = np.zeros(self.period)
            return
        from scipy import signal
        update = self._applied + self.gain * np.roll(e, -self.lead)
        filtered = signal.sosfiltfilt(self.sos, np.tile(update, 3))[self.period:2 * self.period]
        if np.max(np.abs(filtered)) > self.max_correction:
            self.saturated += 1
            filtered = np.clip(filtered, -self.max_correction, self.max_correction)
        self.correction = filtered
        self.periods_learnt += 1

    def periods_to_settle(self, tolerance: float = 0.1, tail: int = 20) -> int | None:
        """Periods until the error stays within ``tolerance`` of where it ends (the median of the
        last ``tail`` periods), or None with too few periods.
        """
        r = np.asarray(self.rms_per_period)
        if r.size < 2 * tail:
            return None
        end = float(np.median(r[-tail:]))
        above = np.flatnonzero(r > (1 + tolerance) * end)
        return int(above[-1] + 1) if above.size else 0
