# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Where does the residual sit? Phases of the drive, bins of amplitude and rate, spectrum, lag."""
from __future__ import annotations

import numpy as np
from scipy import signal

PHASES = ("move", "dwell", "reversal", "step")


def drive_phases(x: np.ndarray, sample_time: float, window_s: float = 0.02) -> np.ndarray:
    """Label every sample of the drive as move, dwell, reversal or step; shape (N,) of str.

    - step: within ``window_s`` after a one-sample jump larger than 5 % of the drive span;
    - reversal: within ``window_s`` of a change of direction of the drive;
    - dwell: the drive rate below 0.5 % of its largest value;
    - move: everything else.
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    w = max(2, int(round(window_s / sample_time)))
    dx = np.diff(x, prepend=x[:1])
    span = float(np.ptp(x)) or 1.0
    labels = np.full(n, "move", dtype=object)
    steps = np.abs(dx) > 0.05 * span
    smooth_rate = np.abs(np.where(steps, 0.0, dx))
    peak = float(smooth_rate.max()) or 1.0
    labels[smooth_rate < 0.005 * peak] = "dwell"
    moving = np.flatnonzero(smooth_rate >= 0.005 * peak)
    if moving.size > 1:
        direction = np.sign(dx[moving])
        turns = moving[1:][direction[1:] != direction[:-1]]
        for k in turns:
            labels[max(0, k - w):k + w] = "reversal"
    for k in np.flatnonzero(steps):
        labels[k:k + w] = "step"
    return labels


def segments(t: np.ndarray, labels: np.ndarray, residual: np.ndarray, min_samples: int = 5) -> list[dict]:
    """Runs of one phase with their residual rms (runs shorter than min_samples merge into the previous)."""
    out: list[dict] = []
    start = 0
    n = labels.shape[0]
    for k in range(1, n + 1):
        if k == n or labels[k] != labels[start]:
            if out and (k - start) < min_samples:
                out[-1]["_end"] = k
            else:
                out.append({"phase": str(labels[start]), "_start": start, "_end": k})
            start = k
    for seg in out:
        s, e = seg.pop("_start"), seg.pop("_end")
        seg.update(t_start=float(t[s]), t_end=float(t[e - 1]), residual_rms=float(np.sqrt(np.mean(residual[s:e] ** 2))),
                   samples=int(e - s))
    return out


def by_phase(labels: np.ndarray, residual: np.ndarray) -> dict:
    return {p: {"residual_rms": float(np.sqrt(np.mean(residual[labels == p] ** 2))),
                "samples": int(np.sum(labels == p))}
            for p in PHASES if np.any(labels == p)}


def binned_rms(values: np.ndarray, residual: np.ndarray, bins: int = 8) -> dict:
    """Residual rms in quantile bins of ``values`` (amplitude |x| or rate |dx/dt|)."""
    edges = np.unique(np.quantile(values, np.linspace(0, 1, bins + 1)))
    if edges.size < 2:
        return {"edges": edges.tolist(), "residual_rms": [float(np.sqrt(np.mean(residual ** 2)))]}
    idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, edges.size - 2)
    rms = [float(np.sqrt(np.mean(residual[idx == i] ** 2))) if np.any(idx == i) else 0.0 for i in range(edges.size - 1)]
    return {"edges": edges.tolist(), "residual_rms": rms}


def spectrum(x: np.ndarray, residual: np.ndarray, sample_time: float) -> dict:
    """Welch spectrum of the residual and its coherence with the drive (scipy.signal).

    The 99 % null bound of the coherence estimate for K averaged segments is
    ``1 - 0.01^(1/(K-1))``; coherence above it means the residual is linearly related to
    the drive at that frequency.
    """
    fs = 1.0 / sample_time
    nper = int(min(x.shape[0] // 8, max(256, 2 ** int(np.log2(fs)))))
    nper = max(nper, 16)
    f, p = signal.welch(residual, fs=fs, nperseg=nper)
    _, coh = signal.coherence(x, residual, fs=fs, nperseg=nper)
    k = max(2, 2 * x.shape[0] // nper - 1)
    bound = 1.0 - 0.01 ** (1.0 / (k - 1))
    return {"frequency_hz": f.tolist(), "psd": p.tolist(), "coherence": coh.tolist(), "coherence_bound": float(bound)}


def lag(signal_a: np.ndarray, residual: np.ndarray, sample_time: float, max_lag: int = 50) -> dict:
    """Lag [s] and value of the largest normalised cross-correlation of the residual with ``signal_a``."""
    a = signal_a - signal_a.mean()
    r = residual - residual.mean()
    denom = float(np.linalg.norm(a) * np.linalg.norm(r)) or 1.0
    full = signal.correlate(r, a, mode="full", method="fft") / denom
    lags = signal.correlation_lags(r.size, a.size, mode="full")
    keep = np.abs(lags) <= max_lag
    i = int(np.argmax(np.abs(full[keep])))
    return {"lag_s": float(lags[keep][i] * sample_time), "correlation": float(full[keep][i])}


def where(t: np.ndarray, x: np.ndarray, residual: np.ndarray, labels: np.ndarray, prediction: np.ndarray,
          sample_time: float, flag: float) -> dict:
    """The localisation of ``residual`` (N,) of the nominal's ``prediction`` (N,) for drive ``x``
    (N,) with phases ``labels``: segments (flagged above ``flag``), by phase, amplitude, rate,
    frequency and lag.
    """
    segs = segments(t, labels, residual)
    for s in segs:
        s["flagged"] = bool(s["residual_rms"] > flag)
    rate = np.abs(np.diff(x, prepend=x[:1])) / sample_time
    return {
        "segments": segs,
        "by_phase": by_phase(labels, residual),
        "by_amplitude": binned_rms(np.abs(x - np.median(x)), residual),
        "by_rate": binned_rms(rate, residual),
        "spectrum": spectrum(x, residual, sample_time),
        "lag_drive": lag(x, residual, sample_time),
        "lag_prediction_rate": lag(np.gradient(prediction), residual, sample_time),
        "flag_threshold": flag,
    }
