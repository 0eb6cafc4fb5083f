# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The inverse of the dynamics around the hysteresis: exact for a delay and a low-pass, zero-phase
and stable for a resonance over every value the diagnosis can report (ROS-free).
"""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from piezo_hysteresis import ModelError
from piezo_hysteresis.model.dynamics import DriveInverse, Dynamics, OutputInverse
from piezo_hysteresis.physics import dynamics_of
from piezo_hysteresis.physics.processors import FirstOrderLowPass, SecondOrderDynamics, TimeDelay

TS = 1e-3


def chunked(process, signal, sizes=(7, 1, 33, 10)):
    """``process`` fed in chunks of varying size (the compensator gets 10 at a time)."""
    out, start, i = [], 0, 0
    while start < signal.size:
        n = sizes[i % len(sizes)]
        out.append(process(signal[start:start + n]))
        start, i = start + n, i + 1
    return np.concatenate(out)


@pytest.mark.parametrize("cutoff", [0.5, 30.0, 450.0])
def test_the_low_pass_inverse_leads_its_lag_in_chunks_and_holds_a_level_exactly(cutoff):
    """Through the inverse and then the low-pass (scipy's butter(1), written independently), a
    sine at a sixth of the cutoff comes out within 1 % of itself, a level exactly, chunked or not.
    """
    from scipy import signal
    b, a = signal.butter(1, cutoff, fs=1 / TS)
    n = 40_000
    t = np.arange(n) * TS
    target = np.sin(2 * np.pi * cutoff / 6 * t)
    u = chunked(DriveInverse(Dynamics(TS, amplifier_cutoff_hz=cutoff)), target)
    np.testing.assert_allclose(u, DriveInverse(Dynamics(TS, amplifier_cutoff_hz=cutoff))(target), atol=1e-12)
    settled = slice(n // 2, n)
    assert np.max(np.abs(signal.lfilter(b, a, u)[settled] - target[settled])) < 0.01
    level = chunked(DriveInverse(Dynamics(TS, amplifier_cutoff_hz=cutoff), initial=2.0), np.full(500, 2.0))
    np.testing.assert_allclose(FirstOrderLowPass(cutoff, TS, initial=2.0)(level), 2.0, atol=1e-12)


def test_a_delay_is_compensated_by_commanding_exactly_d_samples_ahead():
    d = Dynamics(TS, delay_s=0.0032)
    assert d.delay_samples == 3 and d.preview == 3
    y = np.sin(np.arange(500) * 0.03)
    ahead = np.concatenate([y[d.delay_samples:], np.full(d.delay_samples, y[-1])])   # u(k) = y_d(k + d)
    np.testing.assert_array_equal(TimeDelay(d.delay_samples * TS, TS, initial=ahead[0])(ahead)[3:], y[3:])


@settings(max_examples=40, deadline=None)
@given(resonance=st.floats(2.0, 450.0), damping=st.floats(0.01, 1.0))
def test_the_resonance_inverse_is_stable_and_zero_phase_for_every_reportable_mode(resonance, damping):
    """The diagnosis reports 2-450 Hz and damping 0.01-1 at 1 kHz (candidates.py). ZPETC is FIR
    (stable by construction); the tracking response is real, positive, <= 1 and 1 at DC.
    """
    d = Dynamics(TS, resonance_hz=resonance, damping_ratio=damping)
    h = d.output_fir()
    assert h.size == 5 and np.all(np.isfinite(h))
    f = np.linspace(0.0, 499.0, 300)
    response = d.tracking_response(f)
    np.testing.assert_allclose(response.imag, 0.0, atol=1e-6)
    assert response.real[0] == pytest.approx(1.0, abs=1e-9)
    assert np.all(response.real > -1e-9) and np.all(response.real <= 1.0 + 1e-9)


def test_the_resonance_inverse_tracks_a_scan_line_through_the_stages_mechanics():
    d = Dynamics(TS, resonance_hz=120.0, damping_ratio=0.05)
    t = np.arange(4000) * TS
    y_d = np.sin(2 * np.pi * 5.0 * t) * np.clip(t / 0.2, 0, 1) ** 3
    inverse = OutputInverse(d)
    w = np.concatenate([chunked(inverse.feed, y_d), inverse.flush()])
    assert w.size == y_d.size
    plain = SecondOrderDynamics(120.0, 0.05, TS)(y_d)
    inverted = SecondOrderDynamics(120.0, 0.05, TS)(w)
    rms = lambda e: float(np.sqrt(np.mean(e[500:] ** 2)))           # noqa: E731
    print(f"5 Hz sine through a 120 Hz mode: error rms {rms(plain - y_d):.2e} plain, {rms(inverted - y_d):.2e} "
          "inverted")
    # ZPETC's gain at 5 Hz and 1 kHz is ((1 + cos w) / 2)^2 = 1 - 4.9e-4: what is left of the error.
    assert rms(inverted - y_d) < min(rms(plain - y_d) / 5, 6e-4)


def test_dynamics_from_the_diagnosis_effects_and_bad_values():
    d = dynamics_of({"time_delay": {"delay_s": 0.002}, "amplifier_bandwidth": {"cutoff_hz": 800.0}}, 1e-4)
    assert d.delay_samples == 20 and d.amplifier_cutoff_hz == 800.0 and d.output_preview == 0
    assert "delay 2 ms" in d.describe() and Dynamics(TS).empty
    with pytest.raises(ModelError, match="unknown effects"):
        dynamics_of({"time_dleay": {"delay_s": 0.002}}, TS)
    for bad in (dict(delay_s=-1.0), dict(amplifier_cutoff_hz=600.0), dict(resonance_hz=100.0),
                dict(resonance_hz=float("nan"), damping_ratio=0.1)):
        with pytest.raises(ModelError):
            Dynamics(TS, **bad)
