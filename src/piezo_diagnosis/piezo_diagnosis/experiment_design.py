# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The experiment that settles a tie: a drive that tells tied candidates apart (:func:`design`).

When the report names an effect with equivalents, or lists effects as possible but not
confirmed, the recording's drive could not tell them apart. The drive designed here has
what the separating drives of :data:`~.candidates.SEPARATING_DRIVES` ask for, in one file
(``next_experiment.csv``, header ``t,x``), inside what the recording's drive already did
(its range, its fastest slew, its sample time), so that it is safe to play on the same stage:

1. a rest at the low end of the range, a step up at the fastest slew seen and a dwell at the
   high end (a delay shifts the step, a low-pass rounds it, a resonance rings after it,
   creep follows it, saturation holds flat at the top), a step down to the centre and a dwell;
2. the same amplitude at two rates, the recording's own and three times it (a delay shifts
   both by the same time, a low-pass lags the faster one more, rate-dependent hysteresis
   widens the faster loop without a shift, a static loop stays the same);
3. a dwell at the centre reached slowly (a drift moves on, creep after no step does not).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from piezo_hysteresis.physics import separating_drive


#: The longest dwell [s]: a longer time constant is long creep or drift, told apart by the drift's persistence.
MAX_DWELL_S = 10.0


@dataclass(frozen=True, eq=False)
class Design:
    """A designed drive and why.

    Attributes
    ----------
    t, x : ndarray, shape (M,)
        Time [s] from 0 at the recording's sample time, and the drive [V].
    tied : list of (str, str)
        The candidate pairs it is to tell apart (an effect and "" for a possible effect alone).
    reasons : list of str
        What tells each pair apart.
    """

    t: np.ndarray
    x: np.ndarray
    tied: list
    reasons: list

    def to_dict(self) -> dict:
        return {"file": "next_experiment.csv", "duration_s": float(self.t[-1] + (self.t[1] - self.t[0])),
                "samples": int(self.t.shape[0]), "x_min": float(self.x.min()), "x_max": float(self.x.max()),
                "max_slew_v_per_s": float(np.max(np.abs(np.diff(self.x))) / (self.t[1] - self.t[0])),
                "tied": [list(p) for p in self.tied], "reasons": list(self.reasons)}


def tied_pairs(effects: list[dict], possible: list[dict]) -> list[tuple[str, str]]:
    """Pairs the report could not decide: each accepted effect with its equivalents, and each
    possible (unconfirmed) effect with the strongest accepted one, or alone ("") if none.
    """
    pairs = []
    for e in effects:
        pairs += [(e["name"], q["name"]) for q in e.get("equivalent", [])]
    top = effects[0]["name"] if effects else ""
    pairs += [(top, p["name"]) if top else (p["name"], "") for p in possible]
    seen, out = set(), []
    for a, b in pairs:
        key = frozenset({a, b})
        if a != b and key not in seen:
            seen.add(key)
            out.append((a, b))
    return out


def _longest_time_constant(entries: list[dict]) -> float:
    """[s] the slowest time scale among the candidates' parameters (creep, low-pass, resonance)."""
    tau = 0.0
    for e in entries:
        p = e.get("params", {})
        if "time_constant_s" in p:
            tau = max(tau, float(p["time_constant_s"]))
        if p.get("cutoff_hz"):
            tau = max(tau, 1.0 / (2 * math.pi * float(p["cutoff_hz"])))
        if p.get("resonance_hz") and p.get("damping_ratio"):
            tau = max(tau, 1.0 / (2 * math.pi * float(p["resonance_hz"]) * float(p["damping_ratio"])))
    return tau


def _dominant_frequency(x: np.ndarray, sample_time: float) -> float:
    """[Hz] the drive's strongest frequency above DC (Welch), or 0 if it has none."""
    n = x.shape[0]
    f, pxx = signal.welch(x - x.mean(), fs=1.0 / sample_time, nperseg=min(n, 1 << 14))
    return float(f[1:][np.argmax(pxx[1:])]) if f.size > 1 and np.any(pxx[1:] > 0) else 0.0


def _ramp(start: float, end: float, slew: float, sample_time: float) -> np.ndarray:
    """From ``start`` to ``end`` (exclusive of ``start``) along a quintic whose peak slew is ``slew``
    (its peak rate is 15/8 of its mean rate).
    """
    duration = max(15.0 / 8.0 * abs(end - start) / slew, sample_time)
    s = np.arange(1, int(math.ceil(duration / sample_time)) + 1) * sample_time / duration
    s = np.minimum(s, 1.0)
    return start + (end - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def design(x: np.ndarray, sample_time: float, effects: list[dict], possible: list[dict]) -> Design | None:
    """The drive that tells the report's tied candidates apart, or None if nothing is tied.

    Parameters
    ----------
    x : ndarray, shape (N,)
        The recording's drive [V]: the designed one stays inside its range and its fastest slew.
    sample_time : float
        [s], the recording's.
    effects, possible : list of dict
        report.json's ``effects`` and ``unconfirmed``.
    """
    tied = tied_pairs(effects, possible)
    if not tied:
        return None
    lo, hi = float(np.min(x)), float(np.max(x))
    rate = np.abs(np.diff(x)) / sample_time
    slew = float(np.quantile(rate[rate > 0], 0.99)) if np.any(rate > 0) else 0.0
    if not (hi > lo and slew > 0):
        return None
    span, centre = hi - lo, 0.5 * (lo + hi)
    duration = x.shape[0] * sample_time
    dwell = min(MAX_DWELL_S, max(0.5, 5.0 * _longest_time_constant(effects + possible
                                                                      + [q for e in effects
                                                                         for q in e.get("equivalent", [])])))
    # The recording's own rate, and three times it, at one amplitude both can keep to within the slew.
    f1 = _dominant_frequency(x, sample_time) or 1.0 / duration
    f1 = min(max(f1, 4.0 / duration), 0.02 / sample_time)
    periods = max(3, int(math.ceil(1.0 * f1)))             # at least 3 periods, or about 1 s, of each
    # Whole periods in whole samples, so each tone starts and ends at the centre without a jump.
    lengths = [max(1, int(round(periods / f / sample_time))) for f in (f1, 3 * f1)]
    rates = [periods / (m * sample_time) for m in lengths]
    amplitude = min(0.45 * span, slew / (2 * math.pi * rates[1]))
    pieces = [np.full(int(round(dwell / sample_time)), lo)]
    for level in (lo + 0.95 * span, centre):
        pieces.append(_ramp(pieces[-1][-1], level, slew, sample_time))
        pieces.append(np.full(int(round(dwell / sample_time)), level))
    for f, m in zip(rates, lengths):
        k = np.arange(1, m + 1) * sample_time
        pieces.append(centre + amplitude * np.sin(2 * np.pi * f * k))
    pieces.append(_ramp(pieces[-1][-1], centre, 0.1 * slew, sample_time))
    pieces.append(np.full(int(round(dwell / sample_time)), centre))
    drive = np.clip(np.concatenate(pieces), lo, hi)
    reasons = [f"{a} or {b}: {separating_drive(a, b)}" if b else
               f"{a}: possible, not confirmed; the drive's steps, dwells and second rate may confirm it"
               for a, b in tied]
    return Design(np.arange(drive.shape[0]) * sample_time, drive, tied, reasons)


def write_csv(d: Design, path) -> None:
    """``next_experiment.csv``: header ``t,x``."""
    np.savetxt(path, np.column_stack([d.t, d.x]), delimiter=",", header="t,x", comments="", fmt="%.9g")
