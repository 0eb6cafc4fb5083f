# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The signal processors of the optional stage physics beyond the MPI + creep model.

The effects themselves -- names, parameters, ranges, stage fields -- are the classes of
:mod:`piezo_hysteresis.physics` beside this module, which run these processors: the simulated stage
(:mod:`piezo_hysteresis.sim.stage`) switches them on from its parameters and the diagnosis
fits them with the very same code, so a fitted effect written to ``sim_params.yaml``
simulates what the diagnosis saw.

Every processor is stateful and chunk-invariant: feeding a signal in pieces (the stage
node gets 10 samples at a time) gives the same output as feeding it whole (tested).

Where each one acts, in signal order::

    x -> time_delay -> slew_rate_limit -> amplifier_bandwidth -> MPI actuator
      (play thresholds widened by rate_dependent_hysteresis) -> long_creep
      -> actuator_dynamics -> saturation -> + cross_coupling -> sensor (+ output_drift)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis import _kernels
from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.model.dynamics import first_order_low_pass, sampled_resonance


def _signal():
    """scipy.signal, imported on first use: it costs about 2 s of start-up on these machines, and
    a stage without a filtering effect (the default) never needs it.
    """
    from scipy import signal
    return signal

def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ModelError(f"{name} must be a finite number > 0, got {value!r}")
    return value


class TimeDelay:
    """``v(k) = u(k - d / T_s)``, fractional delays by linear interpolation between samples.

    The signal before the first sample is ``initial`` (a stage at rest: 0 V).
    """

    def __init__(self, delay_s: float, sample_time: float, initial: float = 0.0):
        d = float(delay_s) / _positive(sample_time, "sample time")
        if not (math.isfinite(d) and d >= 0):
            raise ModelError(f"delay_s must be >= 0, got {delay_s!r}")
        self.whole, self.fraction = int(math.floor(d)), d - math.floor(d)
        self.history = np.full(self.whole + 1, float(initial))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        n, h = u.shape[0], self.history.shape[0]
        full = np.concatenate([self.history, u])
        # full[h + k] is u(k); u(k - whole) and u(k - whole - 1) sit whole and whole + 1 earlier.
        idx = h + np.arange(n) - self.whole
        v = (1.0 - self.fraction) * full[idx] + self.fraction * full[idx - 1]
        self.history = full[-h:]
        return v


class FirstOrderLowPass:
    """The amplifier's ``1 / (1 + s / (2 pi f_c))``, bilinear and prewarped at f_c
    (:func:`~piezo_hysteresis.model.dynamics.first_order_low_pass`, as ``scipy.signal.butter(1,
    f_c, fs=...)``): unity DC gain, -3 dB at f_c.
    """

    def __init__(self, cutoff_hz: float, sample_time: float, initial: float = 0.0):
        cutoff_hz, sample_time = _positive(cutoff_hz, "cutoff_hz"), _positive(sample_time, "sample time")
        if cutoff_hz * sample_time >= 0.5:
            raise ModelError(f"cutoff_hz {cutoff_hz} is at or above the Nyquist frequency {0.5 / sample_time} Hz")
        self.b, self.a = first_order_low_pass(cutoff_hz, sample_time)
        # At rest at `initial`: input and output there (lfilter's direct form II transposed state).
        self.zi = np.array([(self.b[1] - self.a[1]) * float(initial)])

    def __call__(self, u: np.ndarray) -> np.ndarray:
        v, self.zi = _signal().lfilter(self.b, self.a, np.asarray(u, dtype=np.float64), zi=self.zi)
        return v


class SlewRateLimit:
    """``v(k) = v(k-1) + clip(u(k) - v(k-1), +-s T_s)``: the amplifier's current limit."""

    def __init__(self, slew_v_per_s: float, sample_time: float, initial: float = 0.0):
        self.step = _positive(slew_v_per_s, "slew_v_per_s") * _positive(sample_time, "sample time")
        self.last = float(initial)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        out, self.last = _kernels.slew_limit(np.ascontiguousarray(u, dtype=np.float64), self.step, self.last)
        return out


class RateDependentPlay:
    """Play operators whose thresholds widen with the drive rate (rate-dependent hysteresis).

    ``r_i(k) = r_i (1 + c |x(k) - x(k-1)| / T_s)`` in Eq. (1), with ``c`` =
    ``rate_gain_s_per_v`` [s/V]: the loop grows with speed and is the rate-independent
    one in dwells. The first operator (r = 0) stays the identity.
    """

    def __init__(self, thresholds: np.ndarray, rate_gain_s_per_v: float, sample_time: float,
                 state: np.ndarray | None = None, last_input: float = 0.0):
        self.r = np.asarray(thresholds, dtype=np.float64)
        self.c = float(rate_gain_s_per_v) / _positive(sample_time, "sample time")
        if not (math.isfinite(self.c) and self.c >= 0):
            raise ModelError(f"rate_gain_s_per_v must be >= 0, got {rate_gain_s_per_v!r}")
        self.state = np.zeros_like(self.r) if state is None else np.array(state, dtype=np.float64)
        self.last = float(last_input)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        out, self.state = _kernels.rate_dependent_play(x, self.r, self.c, self.state, self.last)
        if x.size:
            self.last = float(x[-1])
        return out


class LongCreep:
    """``v = u + g (LP_T[u] - u)``: a further first-order creep with time constant T.

    After a step of size D the output jumps by (1 - g) D and creeps the remaining g D with
    time constant T; the static gain is unchanged.
    """

    def __init__(self, time_constant_s: float, gain: float, sample_time: float):
        a = math.exp(-_positive(sample_time, "sample time") / _positive(time_constant_s, "time_constant_s"))
        self.gain = float(gain)
        if not (math.isfinite(self.gain) and -1 < self.gain < 1):
            raise ModelError(f"long_creep gain must be within (-1, 1), got {gain!r}")
        self.b, self.a = np.array([1.0 - a]), np.array([1.0, -a])
        self.zi = np.zeros(1)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        lp, self.zi = _signal().lfilter(self.b, self.a, u, zi=self.zi)
        return u + self.gain * (lp - u)


class SecondOrderDynamics:
    """Actuator mechanics ``w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)``, bilinear and prewarped at the
    resonance (:func:`~piezo_hysteresis.model.dynamics.sampled_resonance`).

    Unity DC gain, so the hysteresis sets the static response and this only the transients.
    """

    def __init__(self, resonance_hz: float, damping_ratio: float, sample_time: float):
        wn = 2 * math.pi * _positive(resonance_hz, "resonance_hz")
        zeta = _positive(damping_ratio, "damping_ratio")
        ts = _positive(sample_time, "sample time")
        if wn * ts / (2 * math.pi) >= 0.5:
            raise ModelError(f"resonance_hz {resonance_hz} is at or above the Nyquist frequency {0.5 / ts} Hz")
        self.b, self.a = sampled_resonance(resonance_hz, zeta, ts)
        self.zi = np.zeros(max(len(self.a), len(self.b)) - 1)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        v, self.zi = _signal().lfilter(self.b, self.a, np.asarray(u, dtype=np.float64), zi=self.zi)
        return v


@dataclass
class Saturation:
    """``v = clip(u, -limit, +limit)``: a mechanical end stop."""

    limit: float

    def __post_init__(self):
        _positive(self.limit, "saturation limit")

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return np.clip(u, -self.limit, self.limit)


class Drift:
    """``v(k) = u(k) + drift (k T_s)``: slow additive drift (thermal), independent of the input."""

    def __init__(self, drift_per_s: float, sample_time: float):
        self.per_sample = float(drift_per_s) * _positive(sample_time, "sample time")
        self.k = 0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        v = u + self.per_sample * (self.k + np.arange(u.shape[0]))
        self.k += u.shape[0]
        return v
