# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from piezo_hysteresis import ModelError
from piezo_hysteresis.model.operators import (
    creep_batch,
    creep_gains,
    creep_step,
    dead_zone,
    play_and_creep_batch,
    play_batch,
    play_step,
    superposition_operators,
)

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
thresholds = arrays(np.float64, st.integers(1, 6), elements=st.floats(0, 3)).map(np.sort)


@given(x=arrays(np.float64, st.integers(1, 700), elements=finite), r=thresholds, seed=st.integers(0, 1000))
def test_play_batch_equals_per_sample(x, r, seed):
    init = np.random.default_rng(seed).uniform(-2, 2, r.shape)
    batch = play_batch(x, r, init)
    state = init.copy()
    for k, xk in enumerate(x):
        state = play_step(xk, state, r)
        np.testing.assert_allclose(batch[k], state, rtol=0, atol=1e-12)


def test_play_operator_definition():
    # Eq. (1) by hand: threshold 1, rising to 3, back to 0.
    out = play_batch(np.array([0.0, 2.0, 3.0, 2.5, 0.0]), np.array([0.0, 1.0]))
    np.testing.assert_array_equal(out[:, 0], [0, 2, 3, 2.5, 0])
    np.testing.assert_array_equal(out[:, 1], [0, 1, 2, 2, 1])


@given(x=arrays(np.float64, st.integers(1, 300), elements=finite), r=thresholds, seed=st.integers(0, 1000))
def test_creep_batch_equals_per_sample(x, r, seed):
    rng = np.random.default_rng(seed)
    gains = creep_gains(1.0 / (10.0 ** np.arange(4) * 1e-3), 1e-3)
    init = rng.uniform(-1, 1, (r.shape[0], 4))
    out, final = creep_batch(x, r, gains, init)
    state = init.copy()
    for k, xk in enumerate(x):
        # Bit for bit: the batch loop is the step's arithmetic in place (identification and
        # the compensator's running state must not drift apart by rounding).
        np.testing.assert_array_equal(out[k], state.mean(axis=1))
        state = creep_step(xk, state, r, gains)
    np.testing.assert_array_equal(final, state)


@given(x=arrays(np.float64, st.integers(1, 50), elements=finite), n_eigenvalues=st.integers(1, 12))
def test_creep_batch_mean_matches_numpy_mean_for_any_number_of_eigenvalues(x, n_eigenvalues):
    r = np.array([0.0, 0.5])
    gains = creep_gains(np.geomspace(1000.0, 0.01, n_eigenvalues), 1e-3)
    out, _ = creep_batch(x, r, gains)
    state = np.zeros((2, n_eigenvalues))
    for k, xk in enumerate(x):
        np.testing.assert_allclose(out[k], state.mean(axis=1), rtol=1e-14, atol=1e-15)
        state = creep_step(xk, state, r, gains)


@given(x=arrays(np.float64, st.integers(0, 300), elements=finite), rp=thresholds, rc=thresholds,
       n_eigenvalues=st.integers(0, 6), seed=st.integers(0, 1000))
def test_one_pass_bank_is_play_batch_and_creep_batch(x, rp, rc, n_eigenvalues, seed):
    rng = np.random.default_rng(seed)
    gains = creep_gains(np.geomspace(1000.0, 0.01, n_eigenvalues), 1e-3)
    play0, creep0 = rng.uniform(-2, 2, rp.shape), rng.uniform(-1, 1, (rc.shape[0], n_eigenvalues))
    plays, creeps, play_final, creep_final = play_and_creep_batch(x, rp, rc, gains, play0, creep0)
    expected_plays = play_batch(x, rp, play0)
    expected_creeps, expected_creep_final = creep_batch(x, rc, gains, creep0)
    np.testing.assert_allclose(plays, expected_plays, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(creeps, expected_creeps)
    np.testing.assert_allclose(play_final, expected_plays[-1] if x.size else play0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(creep_final, expected_creep_final)


def test_one_pass_bank_refuses_wrong_initial_states():
    with pytest.raises(ModelError, match="play initial"):
        play_and_creep_batch(np.zeros(3), np.array([0.0, 1.0]), np.array([0.5]), np.array([0.1]), np.zeros(3))
    with pytest.raises(ModelError, match="initial creep state"):
        play_and_creep_batch(np.zeros(3), np.array([0.0]), np.array([0.5]), np.array([0.1]), None, np.zeros((2, 1)))


def test_creep_element_converges_to_dead_zone_edge():
    # A step to 2 with threshold 0.5: the element creeps to 2 - 0.5 and stops there.
    gains = creep_gains(np.array([1000.0, 10.0]), 1e-3)
    out, final = creep_batch(np.full(3000, 2.0), np.array([0.5]), gains)
    np.testing.assert_allclose(final, 1.5, atol=1e-9)
    assert np.all(np.diff(out[:, 0]) >= 0)
    assert dead_zone(np.array(0.3), 0.5) == 0.0


def test_superposition_centre_is_identity():
    r = np.array([-2.0, -1.0, 0.0, 1.5])
    z = np.array([-3.0, -0.5, 0.7, 2.0])
    s = superposition_operators(z, r)
    np.testing.assert_array_equal(s[:, 2], z)                    # ERRATA item 1: S_0[x] = x
    np.testing.assert_array_equal(s[:, 0], [-1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(s[:, 3], [0.0, 0.0, 0.0, 0.5])
    np.testing.assert_array_equal(superposition_operators(0.7, r), s[2])


@given(x=st.floats(-10, 10), r=thresholds, seed=st.integers(0, 1000))
def test_the_in_place_creep_step_is_the_dead_zone_definition_bit_for_bit(x, r, seed):
    """creep_step (and Γ⁻¹'s in-place path through it) computes ERRATA item 3's
    ``y + g DZ_r(x - y)`` with DZ_r(u) = max(u - r, min(u + r, 0)) exactly.
    """
    rng = np.random.default_rng(seed)
    gains = creep_gains(np.geomspace(1000.0, 0.01, 5), 1e-3)
    state = rng.uniform(-3, 3, (r.shape[0], 5))
    expected = state + gains[None, :] * dead_zone(x - state, r[:, None])
    np.testing.assert_array_equal(creep_step(x, state, r, gains), expected)
