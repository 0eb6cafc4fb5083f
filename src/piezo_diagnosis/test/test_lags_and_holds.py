# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""A lag between two recordings of one drive measured as a model-free shift would measure it,
and recordings as they come: a hold before the excitation, a drive that never moves (ROS-free).
"""
import numpy as np
import pytest

from piezo_diagnosis import diagnose, statistics
from piezo_diagnosis.candidates import shifted
from piezo_diagnosis.nominal.sim import calibration, robust_error
from piezo_diagnosis.state import Split
from piezo_hysteresis.sim.stage import DEFAULT_AXES, noise_free_output
from piezo_recordings.recording import RecordingError

NOISE = 3e-3


def band_limited_delay(y, samples):
    """``y(k - samples)`` by the phase of the DFT of the signal and its mirror image; written
    here, apart from the diagnosis' own ``shifted``, so that the test checks it.
    """
    ext = np.concatenate([y, y[::-1]])
    spectrum = np.fft.rfft(ext) * np.exp(-2j * np.pi * np.fft.rfftfreq(ext.size) * samples)
    return np.fft.irfft(spectrum, ext.size)[:y.size]


def sine_recording(freq, rate, periods, hold_s=0.0, seed=0):
    """A sine drive ramped in over 3 periods after ``hold_s`` of rest, and the stage's output."""
    rng = np.random.default_rng(seed)
    n = int(round((hold_s + periods / freq) * rate))
    t = np.arange(n) / rate
    s = t - hold_s
    x = np.where(s > 0, 6.0 * np.sin(2 * np.pi * freq * s) * np.clip(s * freq / 3, 0, 1), 0.0)
    return t, x, noise_free_output(DEFAULT_AXES["x"], x), rng


def delay_found(real, sim, t, x, rate):
    report = diagnose({"t": t, "x": x, "y": real}, {"t": t, "x": x, "y": sim}, figures=False)
    found = {e["name"]: e["params"] for e in report.effects}
    assert set(found) == {"time_delay"}, (found, report.verdict)
    print(f"delay found: {found['time_delay']['delay_s'] * rate:.4f} samples at {rate:g} Hz")
    return found["time_delay"]["delay_s"] * rate


@pytest.mark.parametrize("freq,rate,periods", [(1.0, 1000.0, 12), (10.0, 1000.0, 40), (100.0, 10000.0, 150)])
def test_a_recording_and_its_own_delayed_copy_give_the_lag_within_5_percent(freq, rate, periods):
    """The user's simulation is a real run; the recording diagnosed is the same run 1.37
    samples later. The estimate agrees with the shift itself, whatever the surrogate's error.
    """
    t, x, y, rng = sine_recording(freq, rate, periods)
    run = y + NOISE * rng.standard_normal(y.size)
    lag = 1.37
    assert delay_found(band_limited_delay(run, lag), run, t, x, rate) == pytest.approx(lag, rel=0.05)


@pytest.mark.parametrize("freq,rate,periods,noise", [(10.0, 1000.0, 40, NOISE), (100.0, 10000.0, 150, NOISE),
                                                     (20.0, 10000.0, 60, 3.3 * NOISE)])
def test_two_runs_with_noise_of_their_own_give_the_lag_within_5_percent(freq, rate, periods, noise):
    """Two runs of one drive, each with its own sensor noise, one measured 4.4 samples later
    (0.44 ms at 10 kHz): a low-pass or a resonance that smooths the first run's noise does not
    beat the delay. At 20 Hz with 0.065 % of the span as noise in each run the simulation's
    directions had taken all but 0.3 % of the lag (1.4 samples, not named, after a model
    identified on the recording replaced the run for being free of noise).
    """
    t, x, y, rng = sine_recording(freq, rate, periods)
    lag = 4.4
    first = y + noise * rng.standard_normal(y.size)
    second = band_limited_delay(y, lag) + noise * rng.standard_normal(y.size)
    assert delay_found(second, first, t, x, rate) == pytest.approx(lag, rel=0.05)


def test_under_a_slow_drive_two_noisy_runs_leave_a_delay_and_a_low_pass_tied():
    """At 1 Hz a 4.4-sample lag and a 33 Hz low-pass differ by less than the two runs' noise
    (the phase is the same, the low-pass's loss 0.04 %): the report may name either, but must
    hold the other as its equivalent, the lag within 5 %, so that the next experiment is
    designed. Both predictions carry the first run's noise, the delay's moved by 4.4 samples;
    taken for a learnt difference it had made the low-pass better at p = 1e-239 (seed 0).
    """
    t, x, y, rng = sine_recording(1.0, 1000.0, 12)
    lag = 4.4
    first = y + NOISE * rng.standard_normal(y.size)
    second = band_limited_delay(y, lag) + NOISE * rng.standard_normal(y.size)
    report = diagnose({"t": t, "x": x, "y": second}, {"t": t, "x": x, "y": first}, figures=False)
    assert len(report.effects) == 1, report.verdict
    named = report.effects[0]
    group = {named["name"]: named["params"], **{e["name"]: e["params"] for e in named["equivalent"]}}
    assert {"time_delay", "amplifier_bandwidth"} <= set(group), (report.verdict, group)
    assert group["time_delay"]["delay_s"] * 1000.0 == pytest.approx(lag, rel=0.05)


def test_a_shifted_runs_noise_is_not_taken_for_a_better_fit():
    """Two predictions equally good but for the simulation's noise, once shifted by 4.4
    samples: with the relocated noise allowed for, "one is better" at 5 % in about 5 % of
    draws; without, in every draw.
    """
    rng = np.random.default_rng(3)
    n, own, sensor = 4000, 1.0, 1.0
    with_it, without = [], []
    for _ in range(200):
        run = own * rng.standard_normal(n)
        y = sensor * rng.standard_normal(n)
        a, b = run, shifted(run, 4.4)
        both = np.hypot(own, sensor)
        with_it.append(statistics.improvement_p_value(y, a, b, both, statistics.relocated_noise_rms(own, 4.4)))
        without.append(statistics.improvement_p_value(y, a, b, both))
    assert np.mean(np.array(with_it) < 0.05) < 0.12
    assert np.mean(np.array(without) < 0.05) > 0.95


def test_the_shift_is_an_all_pass_at_every_fraction():
    rng = np.random.default_rng(3)
    noise = rng.standard_normal(20000)
    spreads = [np.std(shifted(noise, d)[100:-100]) for d in (0.0, 0.25, 0.5, 1.37, 4.4)]
    assert np.allclose(spreads, spreads[0], rtol=0.02)
    k = np.arange(4000)
    assert np.allclose(shifted(np.sin(0.05 * k), 2.5)[200:-200], np.sin(0.05 * (k - 2.5))[200:-200], atol=1e-6)


def test_the_calibration_of_a_lagging_simulation_keeps_its_gain():
    """A least-squares gain would shrink by cos(phase): 0.65 for 1.37 ms at 100 Hz."""
    k = np.arange(20000)
    sim = 3.0 * np.sin(2 * np.pi * 0.1 * k) + 1.0
    real = 2.0 * (shifted(sim, 1.37) - 1.0) + 0.5
    gain, offset = calibration(sim, real)
    assert gain == pytest.approx(2.0, rel=1e-3) and offset == pytest.approx(0.5 - 2.0, abs=1e-2)


def test_the_noise_floor_is_not_fooled_by_a_fast_residual():
    """Under a 100 Hz drive at 1 kHz a lag's residual changes a lot from sample to sample:
    first differences see it, the spectrum's median does not.
    """
    rng = np.random.default_rng(5)
    k = np.arange(12000)
    lines = 0.5 * np.sin(2 * np.pi * 0.1 * k) + 0.1 * np.sin(2 * np.pi * 0.3 * k)
    residual = lines + 2e-3 * rng.standard_normal(k.size)
    assert statistics.noise_floor(residual) == pytest.approx(2e-3, rel=0.05)


# ------------------------------------------------------------------ the split and holds
def test_the_split_gives_the_training_part_its_share_of_the_excitation():
    k = np.arange(10000)
    steady = np.sin(2 * np.pi * k / 500)
    assert Split.on_excitation(steady, 0.65).n_train == pytest.approx(6500, abs=250)
    held_first = np.where(k < 7000, 0.0, np.sin(2 * np.pi * k / 500))
    split = Split.on_excitation(held_first, 0.65)
    moved = np.abs(np.diff(held_first))
    assert moved[:split.n_train].sum() == pytest.approx(0.5 * moved.sum(), rel=0.01)   # as much as is held out
    dwell_last = np.where(k < 4000, np.sin(2 * np.pi * k / 500), 0.0)
    assert Split.on_excitation(dwell_last, 0.65).n_train == 6500       # the dwell is in both parts
    with pytest.raises(ValueError, match="never moves"):
        Split.on_excitation(np.zeros(5000), 0.65)


def test_a_recording_that_starts_with_a_long_hold_is_diagnosed():
    """The hold takes 70 % of the recording (a sample split would train on the hold alone);
    the recorded run lags the simulated one by 2 samples.
    """
    rate, hold = 1000.0, 7.0
    rng = np.random.default_rng(1)
    t = np.arange(int(10.0 * rate)) / rate
    s = np.clip(t - hold, 0.0, None)
    # Held at the lowest drive, then loops from there whose upper turning point rises.
    x = -6.0 + 6.0 * (1.0 - np.cos(2 * np.pi * 20.0 * s)) * np.clip(0.3 + s / 3.0, 0.0, 1.0) * (s > 0)
    y = noise_free_output(DEFAULT_AXES["x"], x)
    sim = y + NOISE * rng.standard_normal(y.size)
    real = band_limited_delay(y, 2.0) + NOISE * rng.standard_normal(y.size)
    assert delay_found(real, sim, t, x, rate) == pytest.approx(2.0, rel=0.05)


def test_a_drive_that_never_moves_is_a_clear_error():
    t = np.arange(5000) * 1e-3
    with pytest.raises(RecordingError, match="constant"):
        diagnose({"t": t, "x": np.full(t.size, -90.0), "y": np.zeros(t.size)})


def test_a_second_runs_surrogate_is_judged_by_its_typical_error_where_the_drive_moves():
    """How the surrogate of a simulation that is a measurement is chosen (nominal.sim.robust_error):
    a burst over 2 % of the samples (a switch-on's ringing) weighs less than an error everywhere
    else, and a hold of 70 % of the recording does not make the median a measure of the hold.
    """
    n = 10000
    t = np.arange(n) * 1e-3
    x = np.where(t < 7.0, 0.0, np.sin(2 * np.pi * (t - 7.0)))
    y = 2.0 * x
    rng = np.random.default_rng(0)
    ringing = y.copy()
    ringing[7000:7200] += 1.0 * rng.standard_normal(200)
    off_everywhere = y + 0.05 * rng.standard_normal(n)
    rms = lambda p: float(np.sqrt(np.mean((y - p) ** 2)))  # noqa: E731
    assert rms(ringing) > rms(off_everywhere)
    assert robust_error(x, y, ringing) < robust_error(x, y, off_everywhere)
    off_while_moving = y + np.where(x != 0.0, 0.1, 0.0) * rng.standard_normal(n)
    assert robust_error(x, y, off_while_moving) > robust_error(x, y, off_everywhere)


def test_a_delay_before_a_low_pass_in_one_recording_are_composed_and_both_named():
    """A 2 ms delay (the drive's formula at t - tau) before a 15 Hz low-pass (scipy's butter) under
    a 1 Hz + 20 Hz drive, 12 s at 1 kHz: the second drive effect is fitted through the first, as
    the stage composes them. Added to the first's signature instead, the low-pass came out at
    13.6 Hz beside rate-dependent hysteresis, and structure remained.
    """
    from scipy import signal
    rate = 1000.0
    t = np.arange(int(12 * rate)) / rate

    def drive_at(s):
        return (3.0 * np.sin(2 * np.pi * s) + 2.0 * np.sin(2 * np.pi * 20.0 * s + 0.3)) * np.clip(s / 2, 0, 1)
    b, a = signal.butter(1, 15.0, fs=rate)
    real = noise_free_output(DEFAULT_AXES["x"], signal.lfilter(b, a, drive_at(t - 0.002)))
    real = real + NOISE * np.random.default_rng(4).standard_normal(t.size)
    x = drive_at(t)
    found = diagnose({"t": t, "x": x, "y": real}, sim={"t": t, "x": x, "y": noise_free_output(DEFAULT_AXES["x"], x)})
    values = {e["name"]: e["params"] for e in found.effects}
    assert set(values) == {"time_delay", "amplifier_bandwidth"}, found.verdict
    assert values["time_delay"]["delay_s"] == pytest.approx(0.002, abs=0.3 / rate)
    assert values["amplifier_bandwidth"]["cutoff_hz"] == pytest.approx(15.0, rel=0.05)
