# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Model-free estimates of dynamic effects, from the transfer of the nominal prediction to the
recording (Welch's cross-spectrum, ``scipy.signal.csd``): starts for the fits, not results.

A pure delay turns the phase by ``-2 pi f tau`` at every frequency; a first-order low-pass by
``-atan(f / f_c)`` (only the frequencies where the drive has power and the two signals are
coherent are read); a lightly damped mode lifts the residual's spectrum near its frequency
(:func:`resonance`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_COHERENCE = 0.9
MIN_POWER = 1e-3         # of the strongest line's


@dataclass(frozen=True)
class Spectra:
    """Welch spectra of a recording's training part: ``u`` the nominal prediction, ``y`` the
    reading, ``r = y - u`` the residual; each of shape (F,) at frequencies ``f`` [Hz].
    """

    f: np.ndarray
    p_uu: np.ndarray
    p_uy: np.ndarray
    coherence: np.ndarray
    p_rr: np.ndarray


def _segment(n: int) -> int:
    """Welch's segment: a quarter of the record (a power of two, at least 256 samples)."""
    return int(min(n, max(256, 2 ** int(np.log2(n / 4)))))


def spectra(reading: np.ndarray | None, nominal: np.ndarray | None, sample_time: float) -> Spectra | None:
    """The :class:`Spectra` of ``reading`` against ``nominal`` (both (n,)), or None for fewer
    than 64 samples (``Context.spectra`` computes them once per recording).
    """
    if reading is None or nominal is None or reading.shape[0] < 64:
        return None
    from scipy import signal
    u = nominal - nominal.mean()
    y = reading - reading.mean()
    fs = 1.0 / sample_time
    nperseg = _segment(u.shape[0])
    f, p_uy = signal.csd(u, y, fs=fs, nperseg=nperseg)
    _, p_uu = signal.welch(u, fs=fs, nperseg=nperseg)
    _, p_yy = signal.welch(y, fs=fs, nperseg=nperseg)
    _, p_rr = signal.welch(reading - nominal, fs=fs, nperseg=nperseg)
    # (scipy.signal.coherence's own formula, on the spectra it would compute again)
    return Spectra(f, p_uu, p_uy, np.abs(p_uy) ** 2 / p_uu / p_yy, p_rr)


def transfer(c) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(f [Hz], H, weight) at the frequencies worth reading, or None without them.

    ``H`` is the transfer from the nominal prediction to the reading, ``weight`` the
    prediction's power there.
    """
    s = c.spectra
    if s is None:
        return None
    keep = (s.f > 0) & (s.coherence > MIN_COHERENCE) & (s.p_uu > MIN_POWER * s.p_uu.max())
    if not keep.any():
        return None
    return s.f[keep], s.p_uy[keep] / s.p_uu[keep], s.p_uu[keep]


def delay_s(c) -> float | None:
    """The delay whose phase ``-2 pi f tau`` fits the transfer best (weighted least squares), or None."""
    got = transfer(c)
    if got is None:
        return None
    f, h, w = got
    phase = np.unwrap(np.angle(h))
    tau = -float(np.sum(w * phase * f) / (2 * np.pi * np.sum(w * f * f)))
    return tau if tau > 0 else None


def low_pass_cutoff_hz(c) -> float | None:
    """The cutoff ``f / tan(-phase)`` at each read frequency, their power-weighted median, or None."""
    got = transfer(c)
    if got is None:
        return None
    f, h, w = got
    lag = -np.angle(h)
    ok = (lag > 1e-3) & (lag < 1.5)
    if not ok.any():
        return None
    cutoffs, w = f[ok] / np.tan(lag[ok]), w[ok]
    order = np.argsort(cutoffs)
    cumulative = np.cumsum(w[order])
    return float(cutoffs[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def resonance(c) -> tuple[float, float] | None:
    """(frequency [Hz], damping ratio) of a mode from the residual's spectrum, or None.

    Reading ``y = H[u]`` for the prediction ``u``, the residual is ``(H - 1)[u]``: the ratio of
    the residual's spectrum to the prediction's is ``|H - 1|^2``, which a mode lifts to about
    ``(1 / (2 zeta))^2`` at its frequency (a ring after a step, a drive line near it) and leaves
    near 1 above it. Read only where both stand clear of the noise (10 x the residual's level
    above 0.4 f_s, where drives have little power); a peak below 1.5 is no mode.
    """
    s = c.spectra
    if s is None:
        return None
    floor = float(np.median(s.p_rr[s.f > 0.4 / c.sample_time]))
    ok = (s.f > 0) & (s.p_uu > 10 * floor) & (s.p_rr > 10 * floor)
    if not ok.any():
        return None
    ratio = np.sqrt(np.where(ok, s.p_rr / np.maximum(s.p_uu, np.finfo(float).tiny), 0.0))
    i = int(np.argmax(ratio))
    if ratio[i] < 1.5:
        return None
    return float(s.f[i]), float(min(max(1.0 / (2.0 * ratio[i]), 0.02), 1.0))
