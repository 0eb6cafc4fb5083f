# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The effects' model-free estimates (fit starts) on signals written with scipy's filters."""
import math

import numpy as np
import pytest
from scipy import signal

from piezo_hysteresis.physics import Context, estimates, get

FS = 1000.0


def _context(u, y):
    return Context(sample_time=1 / FS, duration=u.size / FS, max_rate=1.0, y_span=float(np.ptp(y)),
                   y_min=float(y.min()), y_max=float(y.max()), reading=y, nominal=u)


def _multisine(n, freqs=(2.0, 7.0, 19.0, 41.0)):
    t = np.arange(n) / FS
    return sum(np.sin(2 * math.pi * f * t + i) for i, f in enumerate(freqs))


def _noise(n, seed=0):
    return 2e-3 * np.random.default_rng(seed).standard_normal(n)


def test_a_delay_is_read_from_the_phase_of_the_cross_spectrum():
    u = _multisine(20_000)
    tau = 3.4e-3
    t = np.arange(u.size) / FS
    y = np.interp(t - tau, t, u) + _noise(u.size)
    assert estimates.delay_s(_context(u, y)) == pytest.approx(tau, rel=0.1)
    assert get("time_delay").estimates(_context(u, y))[0]["delay_s"] == pytest.approx(tau, rel=0.1)


def test_a_low_pass_is_read_from_the_phase_at_each_line():
    u = _multisine(20_000)
    b, a = signal.butter(1, 30.0, fs=FS)
    y = signal.lfilter(b, a, u) + _noise(u.size)
    assert estimates.low_pass_cutoff_hz(_context(u, y)) == pytest.approx(30.0, rel=0.1)


def test_a_mode_is_read_from_the_residuals_spectrum_after_steps():
    levels = np.random.default_rng(3).uniform(-5, 5, size=20)
    u = np.repeat(levels, 500)
    wn, zeta = 2 * math.pi * 120.0, 0.06
    b, a = signal.bilinear([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2], fs=FS)
    zi = signal.lfilter_zi(b, a) * u[0]
    y = signal.lfilter(b, a, u, zi=zi)[0] + _noise(u.size)
    f, z = estimates.resonance(_context(u, y))
    assert f == pytest.approx(120.0, rel=0.05)
    assert z == pytest.approx(zeta, rel=0.5)


def test_nothing_is_estimated_from_what_has_no_such_effect():
    u = _multisine(20_000)
    y = u + _noise(u.size, 1)
    c = _context(u, y)
    assert estimates.resonance(c) is None
    assert get("actuator_dynamics").estimates(c) == []
    short = _context(u[:10], y[:10])
    assert estimates.delay_s(short) is None and estimates.low_pass_cutoff_hz(short) is None
