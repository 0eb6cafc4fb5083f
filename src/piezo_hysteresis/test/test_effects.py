# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Optional stage physics: each effect does what its docstring says, in chunks as whole."""
import dataclasses

import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.trajectory import PickAndPlace
from piezo_hysteresis.physics import processors as effects
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant, noise_free_output

TS = 1e-3


def drive(n=3000, seed=0):
    return PickAndPlace(final_states=(-5.0, -2.0, 0.0, 3.0, 6.0), move_time=(0.02, 0.3), dwell_time=(0.05, 0.3),
                        seed=seed).generate(n)


PROCESSORS = {
    "delay": lambda: effects.TimeDelay(2.4e-3, TS),
    "lowpass": lambda: effects.FirstOrderLowPass(80.0, TS),
    "slew": lambda: effects.SlewRateLimit(300.0, TS),
    "long_creep": lambda: effects.LongCreep(0.5, 0.05, TS),
    "dynamics": lambda: effects.SecondOrderDynamics(150.0, 0.2, TS),
    "drift": lambda: effects.Drift(0.01, TS),
    "rate_play": lambda: effects.RateDependentPlay(np.array([0.0, 0.5, 1.0, 2.0]), 2e-3, TS),
}


@pytest.mark.parametrize("name", sorted(PROCESSORS))
def test_chunked_equals_whole(name):
    x = drive()
    whole = PROCESSORS[name]()(x)
    proc = PROCESSORS[name]()
    pieces = np.concatenate([proc(c) for c in np.array_split(x, [7, 10, 500, 1203, 2999])])
    np.testing.assert_allclose(pieces, whole, rtol=0, atol=1e-12)


def test_delay_shifts_by_whole_and_fractional_samples():
    x = np.arange(10.0)
    np.testing.assert_allclose(effects.TimeDelay(3e-3, TS)(x), [0, 0, 0, 0, 1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(effects.TimeDelay(0.5e-3, TS)(x)[1:], np.arange(9) + 0.5)


def test_lowpass_is_scipys_first_order_butterworth_from_rest():
    from scipy import signal
    rng = np.random.default_rng(3)
    u = 2.0 + rng.standard_normal(500)
    b, a = signal.butter(1, 60.0, fs=1 / TS)
    expected = signal.lfilter(b, a, u - 2.0) + 2.0
    lp = effects.FirstOrderLowPass(60.0, TS, initial=2.0)
    np.testing.assert_allclose(np.concatenate([lp(u[:7]), lp(u[7:])]), expected, atol=1e-12)
    with pytest.raises(ModelError, match="Nyquist"):
        effects.FirstOrderLowPass(500.0, TS)


def test_lowpass_has_unity_dc_gain_and_its_time_constant():
    fc = 10.0
    y = effects.FirstOrderLowPass(fc, TS)(np.ones(2000))
    tau = int(round(1 / (2 * np.pi * fc) / TS))
    assert y[-1] == pytest.approx(1.0, abs=1e-9)
    assert y[tau - 1] == pytest.approx(1 - np.exp(-1), abs=0.01)


def test_slew_limit_bounds_every_step_and_reaches_the_target():
    y = effects.SlewRateLimit(100.0, TS)(np.r_[np.zeros(5), np.full(200, 5.0)])
    assert np.max(np.abs(np.diff(y))) <= 0.1 + 1e-12
    assert y[-1] == 5.0


def test_second_order_rings_at_its_resonance_and_settles_at_one():
    y = effects.SecondOrderDynamics(50.0, 0.05, TS)(np.ones(4000))
    assert y[-1] == pytest.approx(1.0, abs=1e-3)
    peaks = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] > y[2:])) + 1
    period = np.median(np.diff(peaks[:10])) * TS
    assert 1 / period == pytest.approx(50.0 * np.sqrt(1 - 0.05**2), rel=0.05)
    with pytest.raises(ModelError, match="Nyquist"):
        effects.SecondOrderDynamics(600.0, 0.5, TS)


def test_long_creep_keeps_the_static_gain_and_creeps_its_share():
    y = effects.LongCreep(0.2, 0.1, TS)(np.ones(3000))
    assert y[0] == pytest.approx(0.9, abs=0.01)
    assert y[199] == pytest.approx(1 - 0.1 * np.exp(-1), abs=0.002)
    assert y[-1] == pytest.approx(1.0, abs=1e-5)


def test_rate_dependent_play_is_rate_independent_at_zero_gain_and_wider_when_fast():
    from piezo_hysteresis.model.operators import play_batch
    r = np.array([0.0, 0.5, 1.0])
    x = drive(2000)
    np.testing.assert_array_equal(effects.RateDependentPlay(r, 0.0, TS)(x), play_batch(x, r))
    fast = effects.RateDependentPlay(r, 1e-2, TS)(x)
    assert np.array_equal(fast[:, 0], x)           # r = 0 stays the identity
    moving = np.abs(np.diff(x, prepend=0.0)) > 1e-3
    assert np.mean(np.abs(fast[moving, 2] - play_batch(x, r)[moving, 2])) > 1e-3


@pytest.mark.parametrize("field,value", [("delay_s", 2e-3), ("amplifier_cutoff_hz", 60.0), ("slew_v_per_s", 400.0),
                                         ("rate_gain_s_per_v", 1e-3), ("resonance_hz", 120.0),
                                         ("saturation_limit", 5.0), ("drift_per_s", 0.01)])
def test_plant_streams_each_effect_as_the_batch_function_computes_it(field, value):
    """The node's chunked AxisPlant and the diagnosis' noise_free_output are the same physics."""
    p = dataclasses.replace(DEFAULT_AXES["x"], sensor_noise=0.0, adc_bits=32, **{field: value})
    x = drive(2500)
    plant = AxisPlant(p)
    streamed = np.concatenate([plant.sensor(plant.displacement_um(c)) for c in np.array_split(x, 250)])
    batch = noise_free_output(p, x)
    np.testing.assert_allclose(streamed, batch, rtol=0, atol=1e-8)
    off = noise_free_output(DEFAULT_AXES["x"], x)
    assert np.max(np.abs(batch - off)) > 1e-3       # the effect changes the output


def test_long_creep_and_coupling_in_the_plant():
    x = drive(2000)
    p = dataclasses.replace(DEFAULT_AXES["x"], long_creep_time_constant_s=0.3, long_creep_gain=0.02,
                            coupling_gain=0.01, coupling_axis="y")
    other = np.linspace(0, 50, x.size)
    with_c = noise_free_output(p, x, coupled_um=other)
    without = noise_free_output(dataclasses.replace(p, coupling_gain=0.0), x)
    np.testing.assert_allclose(with_c - without, 0.01 * other * p.sensor_gain_per_um, atol=1e-9)


@pytest.mark.parametrize("bad", [dict(delay_s=-1e-3), dict(resonance_hz=float("nan")), dict(long_creep_gain=0.1),
                                 dict(coupling_gain=0.1, coupling_axis="w"), dict(saturation_limit=-1.0)])
def test_bad_effect_parameters_are_refused(bad):
    with pytest.raises(ModelError):
        dataclasses.replace(DEFAULT_AXES["x"], **bad)
