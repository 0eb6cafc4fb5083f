# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator's dynamics chain: exact for a delay, the identity without dynamics, the
measurements paired with the hysteresis input they answer (ROS-free).
"""
import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.model.dynamics import Dynamics
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.runtime.compensator_streams import CompensatorStreams
from piezo_hysteresis.runtime.preview import PreviewChain, read_dynamics, write_dynamics
from piezo_hysteresis.runtime.trajectory import Lookahead, PickAndPlace, TrajectoryStream
from piezo_hysteresis.testing import STRUCTURE

TS = 1e-3
PARAMS = dict(history_samples=65536, causality_tolerance=0.5, weights_wait=0.0, weights_delay=100,
              measurement_timeout=0.0, max_hold_simulated=60000)


def streams(dynamics=None, slew=1000.0):
    core = FeedforwardCompensator(STRUCTURE, 4.0 / 3.0, (-7.5, 7.5), 1000, slew_rate=slew)
    chain = None if dynamics is None else PreviewChain(dynamics, (-7.5, 7.5), slew)
    return CompensatorStreams.from_params(core, PARAMS, chain=chain)


def commands(s, y, chunk=10):
    preview = s.chain.preview if s.chain is not None else 0
    padded = np.concatenate([y, np.full(preview, y[-1])])
    return np.concatenate([s.command(k, y[k:k + chunk], 0, padded[k + chunk:k + chunk + preview])
                           for k in range(0, y.size, chunk)])


def y_desired(n=3000):
    """At rest for 50 samples, then a pick-and-place: the first samples need no command."""
    return np.concatenate([np.zeros(50), PickAndPlace((-2.0, 0.0, 2.0), (0.1, 0.2), (0.05, 0.1), seed=3).generate(
        n - 50)])


def test_without_dynamics_the_chain_is_the_identity():
    y = y_desired()
    np.testing.assert_array_equal(commands(streams(Dynamics(TS)), y), commands(streams(), y))


@pytest.mark.parametrize("d", [1, 3, 17])
def test_a_delay_of_d_samples_is_compensated_by_commands_exactly_d_samples_early(d):
    y = y_desired()
    plain, early = commands(streams(), y), commands(streams(Dynamics(TS, delay_s=d * TS)), y)
    np.testing.assert_array_equal(early[:-d], plain[d:])


def test_a_measurement_pairs_with_the_hysteresis_input_it_answers():
    """With a 3-sample delay the actuator's hysteresis gets u(k - 3): y(k) must go into the
    database beside it, i.e. beside the core's sample k - 3, not beside u(k).
    """
    d = 3
    s = streams(Dynamics(TS, delay_s=d * TS))
    y = y_desired(2500)
    u = commands(s, y)
    hysteresis_input = np.concatenate([np.zeros(d), u[:-d]])
    measured = 0.75 * hysteresis_input                     # any function of the input it answers
    done = []
    for k in range(0, y.size, 10):
        done += s.measured(k, measured[k:k + 10], 0, 0.0)
    database = done[0]
    assert database.first_sample_index == 0
    np.testing.assert_allclose(database.y, 0.75 * u[:1000], atol=1e-12)
    np.testing.assert_allclose(database.x, u[:1000], atol=1e-12)


def test_the_low_pass_inverse_keeps_the_amplifier_limits_and_its_output_is_what_the_actuator_gets():
    s = streams(Dynamics(TS, amplifier_cutoff_hz=5.0), slew=200.0)
    y = np.concatenate([np.zeros(20), np.full(980, 6.0)])  # a step: the inverse asks for a huge command
    u = commands(s, y)
    assert u.max() <= 7.5 and u.min() >= -7.5 and np.max(np.abs(np.diff(u))) <= 200.0 * TS + 1e-12
    assert s.chain.clipped > 0


def test_the_dynamics_file_round_trip_and_refusals(tmp_path):
    path = tmp_path / "dynamics.yaml"
    write_dynamics(path, {"time_delay": {"delay_s": 0.002}, "output_drift": {"drift_per_s": 1e-3},
                          "actuator_dynamics": {"resonance_hz": 200.0, "damping_ratio": 0.05}}, "x", "rec.csv")
    d = read_dynamics(path, TS)
    assert (d.delay_samples, d.resonance_hz, d.damping_ratio, d.preview) == (2, 200.0, 0.05, 4)
    assert "output_drift" not in path.read_text()             # only what a compensator can invert
    (tmp_path / "bad.yaml").write_text("effects: [1, 2]\n")
    with pytest.raises(ModelError, match="expected a mapping"):
        read_dynamics(tmp_path / "bad.yaml", TS)
    with pytest.raises(ModelError, match="dynamics file"):
        read_dynamics(tmp_path / "missing.yaml", TS)


def test_lookahead_serves_consecutive_chunks_with_the_samples_after_them():
    trajectory = PickAndPlace((-1.0, 1.0), seed=2)
    whole = trajectory.generate(1000)
    source = Lookahead(TrajectoryStream(trajectory), total=1000)
    got = [source.chunk(k, 10, 25) for k in range(0, 1000, 10)]
    np.testing.assert_array_equal(np.concatenate([v for v, _ in got]), whole)
    np.testing.assert_array_equal(got[3][1], whole[40:65])
    np.testing.assert_array_equal(got[-1][1], np.full(25, whole[-1]))   # past the run's end: the last held
    with pytest.raises(ModelError, match="consecutive"):
        source.chunk(5, 10)


def test_after_a_takeover_the_commands_are_slew_limited_from_the_input_the_amplifier_holds():
    s = streams(Dynamics(TS, amplifier_cutoff_hz=50.0), slew=100.0)
    s.chain.resume(3.0)                                    # a predecessor left the amplifier at 3 V
    u = s.command(0, np.zeros(10), 0, ())
    assert abs(u[0] - 3.0) <= 100.0 * TS + 1e-12 and np.max(np.abs(np.diff(u))) <= 100.0 * TS + 1e-12
