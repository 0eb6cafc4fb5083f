# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Recordings from actuators that are not this project's model, for tests and studies.

:class:`BoucWenActuator` is a Bouc-Wen hysteresis with linear creep, an output gain and
offset in any unit, sensor noise and quantisation: a different hysteresis family from the
MPI the project identifies and from the simulated stage's plant, so that a fit to its
recordings is earned, not built in. Drives: :func:`decaying_sine`, :func:`sine_with_holds`
(the kinds of lab recording the issue on real actuators describes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from numba import njit

from piezo_hysteresis._checks import ModelError


@njit(cache=True)
def _bouc_wen(u, alpha, beta, gamma, n, substeps):
    """Bouc-Wen state h for the drive u (from rest), ``substeps`` explicit steps per sample."""
    h = np.empty_like(u)
    hk, last = 0.0, 0.0
    for k in range(u.shape[0]):
        step = (u[k] - last) / substeps
        for _ in range(substeps):
            a = abs(hk) ** n
            hk += alpha * step - beta * abs(step) * abs(hk) ** (n - 1) * hk - gamma * step * a
        h[k] = hk
        last = u[k]
    return h


@dataclass(frozen=True)
class BoucWenActuator:
    """``y = offset + gain * (d u - h + creep)`` with ``u = x - x_rest`` and Bouc-Wen ``h``.

    ``dh = (alpha du - beta |du| |h|^(n-1) h - gamma du |h|^n)`` per sample (the classic
    piezo form, Low and Guo 1995); creep is ``d sum_j c_j (LP_{tau_j}[u] - u)``: after a step
    the output jumps by (1 - sum c_j) of its final change and creeps the rest with the time
    constants tau_j.
    """

    d: float = 1.0                  # linear gain [um/V]
    alpha: float = 0.35             # hysteresis amplitude [um/V]
    beta: float = 0.06              # [1/V]
    gamma: float = 0.02             # [1/V]; beta > |gamma| for a clockwise loop
    n: float = 1.0
    creep: tuple = ((0.02, 0.05), (0.02, 1.0))   # (gain, time constant [s]) pairs
    gain: float = 1.0               # output unit per um
    offset: float = 0.0             # output unit
    noise: float = 0.0              # rms, output unit
    quantum: float = 0.0            # converter step, output unit (0: none)
    x_rest: float = 0.0             # the drive the actuator rests at [V]
    substeps: int = 4               # integration steps per sample

    def response(self, x: np.ndarray, sample_time: float, seed: int = 0) -> np.ndarray:
        """Sensor output for the drive ``x`` [V] sampled every ``sample_time`` s; shape (N,)."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 1 or not np.all(np.isfinite(x)):
            raise ModelError("drive must be a finite 1-D signal")
        u = np.ascontiguousarray(x - self.x_rest)
        h = _bouc_wen(u, self.alpha, self.beta, self.gamma, self.n, self.substeps)
        y_um = self.d * u - h
        for gain, tau in self.creep:
            a = math.exp(-sample_time / tau)
            lp = signal.lfilter([1.0 - a], [1.0, -a], u, zi=[0.0])[0]
            y_um = y_um + gain * self.d * (lp - u)
        y = self.offset + self.gain * y_um
        rng = np.random.default_rng(seed)
        if self.noise:
            y = y + self.noise * rng.standard_normal(y.shape)
        if self.quantum:
            y = np.round(y / self.quantum) * self.quantum
        return y


def decaying_sine(duration: float, sample_time: float, frequency: float, centre: float, amplitude: float,
                  decay_s: float, lead_in: float = 0.0, rest: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``x = centre - amplitude exp(-t/decay) cos(2 pi f t)`` after ``lead_in`` seconds at ``rest``.

    Starts at its lowest point, so a unipolar drive ramps up from near its rest.
    Returns (t, x), each shape (N,).
    """
    t = np.arange(int(round(duration / sample_time))) * sample_time
    tau = np.clip(t - lead_in, 0.0, None)
    x = centre - amplitude * np.exp(-tau / decay_s) * np.cos(2 * math.pi * frequency * tau)
    x[t < lead_in] = rest
    return t, x


def sine_with_holds(duration: float, sample_time: float, frequency: float, low: float, high: float,
                    hold_s: float, lead_in: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A sine between ``low`` and ``high`` that holds ``hold_s`` at every extreme and at mid-range.

    Returns (t, x), each shape (N,).
    """
    n = int(round(duration / sample_time))
    t = np.arange(n) * sample_time
    pieces = [np.full(int(round(lead_in / sample_time)), low)]
    quarter = max(1, int(round(0.25 / frequency / sample_time)))
    hold = int(round(hold_s / sample_time))
    centre, amp = 0.5 * (low + high), 0.5 * (high - low)
    phase = 0
    while sum(p.size for p in pieces) < n:
        s = np.arange(1, quarter + 1) / quarter * (math.pi / 2)
        start = phase * math.pi / 2
        seg = centre - amp * np.cos(start + s)
        pieces += [seg, np.full(hold, seg[-1])]
        phase += 1
    x = np.concatenate(pieces)[:n]
    return t, x


def fit_bouc_wen(x: np.ndarray, y: np.ndarray, sample_time: float) -> "BoucWenActuator":
    """The Bouc-Wen actuator (with its two creep terms) closest to ``y`` for the drive ``x``
    in least squares: a simulator of another hysteresis family fitted to the same drive.
    """
    from scipy.optimize import least_squares
    x = np.asarray(x, dtype=np.float64)
    k, c = np.linalg.lstsq(np.column_stack([x, np.ones_like(x)]), y, rcond=None)[0]

    def model(p):
        d, alpha, beta, gamma, g1, g2, offset = p
        return BoucWenActuator(d=d, alpha=alpha, beta=beta, gamma=gamma, creep=((g1, 0.05), (g2, 1.0)),
                               offset=offset)

    p0 = np.array([k, 0.2 * k, 0.1, 0.02, 0.01, 0.01, c])
    lo = np.array([-np.inf, 0.0, 0.0, -np.inf, 0.0, 0.0, -np.inf])
    hi = np.array([np.inf, np.inf, np.inf, np.inf, 0.5, 0.5, np.inf])
    sol = least_squares(lambda p: model(p).response(x, sample_time) - y, p0, bounds=(lo, hi), x_scale="jac",
                        max_nfev=200)
    return model(sol.x)
