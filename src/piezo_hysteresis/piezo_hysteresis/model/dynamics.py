# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The dynamics around the hysteresis, and their inverse with preview (issue 30).

The simulated stage (``physics/processors.py``) and the diagnosis put three linear elements around
the MPI actuator Γ::

    u -> delay d -> amplifier low-pass L -> Γ -> mechanics G (resonance) -> y

With y_d known ahead (the planner has it), each is inverted so that y follows y_d:

- the **delay** exactly, by commanding ``d = round(delay / T_s)`` samples ahead;
- the **first-order low-pass** ``1 / (1 + s / w_c)``, sampled by the bilinear transform
  prewarped at the cutoff (:func:`first_order_low_pass`, what ``scipy.signal.butter(1, f_c, fs=...)``
  gives: -3 dB and 45 degrees of lag at f_c, the continuous lag at low frequencies), by its
  derivative form ``u = x + tau dx/dt`` in backward differences, tau the low-pass' lag at DC:
  causal, FIR and stable for every cutoff (the exact inverse has its pole at z = -1), exact at
  DC in gain and lag, within 0.5 % at a sixth of the cutoff;
- the **resonance** (``w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)``, bilinear and prewarped at the
  resonance: :func:`sampled_resonance`) with the zero-phase-error tracking controller (ZPETC,
  Tomizuka 1987): sampled, it is ``B(z^-1) / A(z^-1)`` with B's double zero at -1, whose exact
  inverse would be a double pole there, ringing at the Nyquist frequency on any model error.
  ZPETC cancels A exactly and B's phase with ``B(z) / B(1)^2``: the tracking transfer is
  ``B(z^-1) B(z) / B(1)^2 = ((1 + cos w) / 2)^2``, real and positive (no phase error), unity at
  DC, 0.95 at 50 Hz and 1 kHz, falling towards the Nyquist frequency. (Its gain raised again
  with the zero-phase ``1 + (1 - cos w)``, Torfs et al. 1992, the raster scans got worse: the
  measured path through the same inverse amplified the sensor noise, and learning at 50
  lines/s and 10 kHz went from 0.0004 to 0.029.) Two samples of preview; FIR, so stable for
  every resonance and damping.

The chain a compensator applies to y_d is therefore
``w = G^-1[y_d]`` (:meth:`Dynamics.output_inverse`) -> ``x* = Γ^-1[w]`` -> ``u = L^-1[x*]``
(:meth:`Dynamics.drive_inverse`), commanded ``d`` samples early. Amplifier limits and slew
are applied to u afterwards: they stay hard.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError


def first_order_low_pass(cutoff_hz: float, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the first-order low-pass ``1 / (1 + s / (2 pi f_c))`` by the bilinear transform
    prewarped at f_c, a[0] = 1: ``scipy.signal.butter(1, f_c, fs=1 / T_s)``, written out.

    Unity DC gain, -3 dB and 45 degrees of lag at f_c exactly, the continuous lag
    ``1 / (2 pi f_c)`` at low frequencies. (A one-pole ``a v(k-1) + (1 - a) u(k)`` with
    ``a = exp(-2 pi f_c T_s)`` lags half a sample less: fitted to a real low-pass its cutoff
    comes out 16 % low at 60 Hz and 1 kHz, 50 % at 300 Hz.)
    """
    wc = math.tan(math.pi * cutoff_hz * sample_time)
    k, p = wc / (1.0 + wc), (1.0 - wc) / (1.0 + wc)
    return np.array([k, k]), np.array([1.0, -p])


def low_pass_lag_samples(cutoff_hz: float, sample_time: float) -> float:
    """The DC group delay of :func:`first_order_low_pass` [samples]: 1 / (2 tan(pi f_c T_s))."""
    return 0.5 / math.tan(math.pi * cutoff_hz * sample_time)


def sampled_resonance(resonance_hz: float, damping_ratio: float, sample_time: float):
    """(b, a) of ``w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)`` by the bilinear transform prewarped at
    the resonance, a[0] = 1 (the simulated stage's SecondOrderDynamics and its inverse here
    use the same).

    Its peak sits at f_r exactly and it adds no lag of its own. (Held by a zero-order hold, the
    mode lagged half a sample more than a mode of the displacement does: fitted to one, the
    lag pushed the frequency to the top of its range, and a delay was named instead.)
    """
    from scipy import signal
    wn = 2 * math.pi * resonance_hz
    warped = 2.0 / sample_time * math.tan(wn * sample_time / 2.0)
    b, a = signal.bilinear([warped ** 2], [1.0, 2 * damping_ratio * warped, warped ** 2], fs=1.0 / sample_time)
    b, a = np.ravel(b), np.ravel(a)
    return b / a[0], a / a[0]


@dataclass(frozen=True)
class Dynamics:
    """Drive- and output-side dynamics to invert (each 0 = absent).

    Parameters
    ----------
    sample_time : float
        T_s [s].
    delay_s : float
        Delay of the drive [s]; inverted to the nearest whole sample.
    amplifier_cutoff_hz : float
        First-order amplifier low-pass [Hz].
    resonance_hz, damping_ratio : float
        The actuator's mechanics [Hz, -].
    """

    sample_time: float
    delay_s: float = 0.0
    amplifier_cutoff_hz: float = 0.0
    resonance_hz: float = 0.0
    damping_ratio: float = 0.0

    def __post_init__(self):
        ts = float(self.sample_time)
        if not (math.isfinite(ts) and ts > 0):
            raise ModelError(f"sample time must be > 0, got {self.sample_time!r}")
        for name in ("delay_s", "amplifier_cutoff_hz", "resonance_hz", "damping_ratio"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ModelError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.amplifier_cutoff_hz and self.amplifier_cutoff_hz >= 0.5 / ts:
            raise ModelError(f"amplifier cutoff {self.amplifier_cutoff_hz} Hz is at or above the Nyquist frequency")
        if self.resonance_hz:
            if self.resonance_hz >= 0.5 / ts:
                raise ModelError(f"resonance {self.resonance_hz} Hz is at or above the Nyquist frequency")
            if not 0 < self.damping_ratio:
                raise ModelError("a resonance needs a damping ratio > 0")

    # ------------------------------------------------------------------ shape
    @property
    def delay_samples(self) -> int:
        return int(round(self.delay_s / self.sample_time))

    @property
    def output_preview(self) -> int:
        """Samples of y_d ahead the output inverse needs (0 or 2)."""
        return 2 if self.resonance_hz else 0

    @property
    def preview(self) -> int:
        """Samples of y_d beyond the one commanded that the whole chain needs."""
        return self.delay_samples + self.output_preview

    @property
    def empty(self) -> bool:
        return not (self.delay_samples or self.amplifier_cutoff_hz or self.resonance_hz)

    def describe(self) -> str:
        parts = []
        if self.delay_s:
            parts.append(f"delay {1e3 * self.delay_s:.3g} ms ({self.delay_samples} samples ahead)")
        if self.amplifier_cutoff_hz:
            parts.append(f"amplifier low-pass {self.amplifier_cutoff_hz:.4g} Hz (its lag led)")
        if self.resonance_hz:
            parts.append(f"resonance {self.resonance_hz:.4g} Hz, damping {self.damping_ratio:.3g} (ZPETC, "
                         f"{self.output_preview} samples preview)")
        return ", ".join(parts) or "none"

    # ------------------------------------------------------------------ filters
    def output_fir(self) -> np.ndarray:
        """h such that ``w(k) = sum_i h[i] y_d(k + 2 - i)`` (i = 0..4) inverts G with ZPETC; [1] without."""
        if not self.resonance_hz:
            return np.array([1.0])
        b, a = sampled_resonance(self.resonance_hz, self.damping_ratio, self.sample_time)
        # w = A(z^-1) B(z) y_d / B(1)^2, B(z) = b0 + b1 z + b2 z^2: one FIR in y_d(k+2 - i).
        forward = b[::-1] / float(np.sum(b)) ** 2              # on y_d(k+2), y_d(k+1), y_d(k)
        return np.convolve(forward, a)                           # times (1 + a1 z^-1 + a2 z^-2)

    @property
    def output_history(self) -> int:
        """Samples of y_d before the one inverted that the output inverse needs (0 or 2)."""
        return self.output_fir().size - 1 - self.output_preview

    def drive_fir(self) -> np.ndarray:
        """g such that ``u(k) = g[0] x*(k) + g[1] x*(k-1)`` inverts the low-pass (``x + tau dx/dt``
        in backward differences, tau its DC lag); [1] without.
        """
        if not self.amplifier_cutoff_hz:
            return np.array([1.0])
        lag = low_pass_lag_samples(self.amplifier_cutoff_hz, self.sample_time)
        return np.array([1.0 + lag, -lag])

    def tracking_response(self, frequencies_hz: np.ndarray) -> np.ndarray:
        """The output chain G ∘ G^-1 at these frequencies (complex): 1 where it is exact."""
        if not self.resonance_hz:
            return np.ones_like(np.asarray(frequencies_hz, dtype=float), dtype=complex)
        from scipy import signal
        b, a = sampled_resonance(self.resonance_hz, self.damping_ratio, self.sample_time)
        w = 2 * np.pi * np.asarray(frequencies_hz, dtype=float) * self.sample_time
        _, g = signal.freqz(b, a, worN=w)
        _, h = signal.freqz(self.output_fir(), [1.0], worN=w)
        return g * h * np.exp(1j * self.output_preview * w)        # h is applied that many samples ahead


class OutputInverse:
    """Stateful G^-1 with preview over a stream of y_d chunks.

    ``feed(y)`` takes the next y_d samples and returns w for the samples whose preview is now
    complete (``output_preview`` samples behind what was fed); ``flush()`` ends the stream, holding the last
    y_d for the missing preview. Before the first sample y_d was at rest at ``initial``.
    """

    def __init__(self, dynamics: Dynamics, initial: float = 0.0):
        self.h = dynamics.output_fir()
        self.ahead = dynamics.output_preview
        self.history = np.full(self.h.size - 1, float(initial))
        self.started = False

    def feed(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=np.float64)
        if self.h.size == 1:
            return self.h[0] * y
        full = np.concatenate([self.history, y])
        # Output n uses full[n + h.size - 1] as y_d(k + ahead): the first `ahead` of the stream are for k < 0.
        w = np.convolve(full, self.h, mode="valid")
        self.history = full[-(self.h.size - 1):]
        if not self.started and y.size:
            self.started = True
            w = w[self.ahead:]
        return w

    def flush(self) -> np.ndarray:
        """w for the last ``ahead`` samples, y_d held at its last value beyond them."""
        if self.ahead == 0:
            return np.empty(0)
        return self.feed(np.full(self.ahead, self.history[-1]))


class DriveInverse:
    """Stateful L^-1 (the amplifier low-pass) over a stream of x* samples (causal, FIR:
    :meth:`Dynamics.drive_fir`).
    """

    def __init__(self, dynamics: Dynamics, initial: float = 0.0):
        self.g = dynamics.drive_fir()
        self.last = float(initial)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if self.g.size == 1 or x.size == 0:
            return x.copy()
        previous = np.concatenate([[self.last], x[:-1]])
        self.last = float(x[-1])
        return self.g[0] * x + self.g[1] * previous


class DriveForward:
    """The amplifier low-pass L itself (:func:`first_order_low_pass`): what the actuator's
    hysteresis gets from commands u, clipped ones included; the identity without a cutoff.
    """

    def __init__(self, dynamics: Dynamics, initial: float = 0.0):
        self.ba = (first_order_low_pass(dynamics.amplifier_cutoff_hz, dynamics.sample_time)
                   if dynamics.amplifier_cutoff_hz else None)
        self.rest(initial)

    def rest(self, value: float) -> None:
        """The low-pass at rest at ``value`` (its input and output there)."""
        self.zi = None if self.ba is None else np.array([(self.ba[0][1] - self.ba[1][1]) * float(value)])
        self.last = float(value)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        if self.ba is None or u.size == 0:
            return u.copy()
        from scipy import signal
        v, self.zi = signal.lfilter(*self.ba, u, zi=self.zi)
        self.last = float(v[-1])
        return v
