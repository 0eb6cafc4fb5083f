# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Learning across the periods of a scan: a repeating error learnt down to the noise, divergence
stopped, nothing learnt before its start (ROS-free).
"""
import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.learning import LineLearning

TS = 1e-3
P = 100


def run(learning, periods, plant, noise=1e-3, seed=0, chunk=10):
    """A loop of ``periods`` periods in chunks: target -> plant(target, k) + noise; a chunk is
    commanded in full before any of it is measured.
    """
    rng = np.random.default_rng(seed)
    k = np.arange(periods * P)
    y_d = np.sin(2 * np.pi * k / P)
    for first in range(0, k.size, chunk):
        target = learning.target(first, y_d[first:first + chunk])
        y = plant(target, first) + noise * rng.standard_normal(target.size)
        learning.measured(first, y)
    return np.asarray(learning.rms_per_period)


def test_a_repeating_error_is_learnt_down_to_the_sensor_noise():
    phase = 2 * np.pi * np.arange(P) / P
    disturbance = 0.2 * np.sin(3 * phase) + 0.1 * np.cos(7 * phase)           # repeats every period
    learning = LineLearning(P, 0.5, 200.0, TS)
    rms = run(learning, 60, lambda target, first: 0.9 * target - disturbance[(first + np.arange(10)) % P])
    print(f"rms per period: first {rms[0]:.4f}, 10th {rms[9]:.4f}, last {rms[-1]:.4f} (noise 0.0010)")
    assert rms[0] > 0.1 and rms[-1] < 0.003 and not learning.stopped
    assert learning.periods_to_settle(tolerance=0.5) < 30


def test_a_loop_that_commands_periods_ahead_of_what_it_measures_learns_as_fast():
    """Chunks of five periods: all five are measured with the correction the chunk was commanded
    with. Updating the newest correction once per period would add the same error five times
    (gain 0.5 acting as 2.5: diverges); the update is built on the correction each period had.
    """
    phase = 2 * np.pi * np.arange(P) / P
    disturbance = 0.2 * np.sin(3 * phase) + 0.1 * np.cos(7 * phase)
    ahead = LineLearning(P, 0.5, 200.0, TS)
    rms = run(ahead, 80, lambda target, first: target - disturbance[(first + np.arange(target.size)) % P],
              chunk=5 * P)
    print(f"commanded five periods ahead: rms first {rms[0]:.4f}, last {rms[-1]:.4f}")
    assert not ahead.stopped and rms[0] > 0.1 and rms[-1] < 0.003


def test_a_loop_the_learning_cannot_follow_is_stopped_and_its_correction_dropped():
    # Half a period of delay: the correction arrives in opposite phase and grows.
    delay = P // 2
    history = np.zeros(10 * P)

    def delayed(target, first):
        history[first % history.size:first % history.size + 10] = target
        return history[(first + np.arange(10) - delay) % history.size]
    learning = LineLearning(P, 1.0, 200.0, TS)
    run(learning, 30, delayed)
    assert "diverges" in learning.stopped and not np.any(learning.correction)


def test_nothing_is_learnt_before_the_start_and_bad_settings_are_refused():
    learning = LineLearning(P, 0.5, 200.0, TS, start=5 * P)
    run(learning, 4, lambda target, first: target + 0.1)
    assert learning.periods_learnt == 0 and not np.any(learning.correction)
    for bad in (dict(period=3), dict(gain=0.0), dict(gain=1.5), dict(cutoff_hz=600.0), dict(lead=P)):
        kwargs = {"period": P, "gain": 0.5, "cutoff_hz": 100.0, "sample_time": TS, **bad}
        with pytest.raises(ModelError):
            LineLearning(**kwargs)
