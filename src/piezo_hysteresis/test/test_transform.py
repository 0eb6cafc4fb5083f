# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
from conftest import STRUCTURE, random_weights, seeds
from hypothesis import given

from piezo_hysteresis.model.operators import play_batch, superposition_operators
from piezo_hysteresis.model.transform import (
    invert_play_parameters,
    invert_play_states,
    invert_superposition_parameters,
    play_state_matrix,
)


@given(seed=seeds)
def test_play_transform_is_an_involution(seed):
    w = random_weights(np.random.default_rng(seed))
    w1, r1 = invert_play_parameters(w.play, STRUCTURE.play_thresholds)
    assert w1[0] > 0 and np.all(w1[1:] <= 0)             # ERRATA item 2: inverse increments are negative
    w2, r2 = invert_play_parameters(w1, r1)
    np.testing.assert_allclose(w2, w.play, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(r2, STRUCTURE.play_thresholds, rtol=1e-12, atol=1e-14)


@given(seed=seeds)
def test_superposition_transform_is_an_involution_and_inverts(seed):
    w = random_weights(np.random.default_rng(seed))
    w_fwd, r_fwd = invert_superposition_parameters(w.superposition, STRUCTURE.superposition_thresholds)
    w_back, r_back = invert_superposition_parameters(w_fwd, r_fwd)
    np.testing.assert_allclose(w_back, w.superposition, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(r_back, STRUCTURE.superposition_thresholds, rtol=1e-12, atol=1e-14)
    z = np.linspace(-8, 8, 401)
    y = superposition_operators(z, r_fwd) @ w_fwd
    assert np.all(np.diff(y) > 0)
    z_back = superposition_operators(y, STRUCTURE.superposition_thresholds) @ w.superposition
    np.testing.assert_allclose(z_back, z, atol=1e-12)


@given(seed=seeds)
def test_initial_state_transform_is_an_involution(seed):
    rng = np.random.default_rng(seed)
    w = random_weights(rng)
    z = rng.uniform(-2, 2, STRUCTURE.n_play)
    w_inv, _ = invert_play_parameters(w.play, STRUCTURE.play_thresholds)
    np.testing.assert_allclose(invert_play_states(w_inv, invert_play_states(w.play, z)), z, atol=1e-12)


@given(seed=seeds)
def test_inverse_play_with_transformed_states_inverts_play(seed):
    """H⁻¹ with z' = T z undoes H from any reachable state (Sec. 3.1)."""
    rng = np.random.default_rng(seed)
    w = random_weights(rng)
    r = STRUCTURE.play_thresholds
    x = np.cumsum(rng.normal(0, 0.3, 400))
    history = play_batch(x, r)
    v = history @ w.play
    w_inv, r_inv = invert_play_parameters(w.play, r)
    z0 = history[199]
    q = play_batch(v[200:], r_inv, play_state_matrix(w.play) @ z0)
    np.testing.assert_allclose(q @ w_inv, x[200:], atol=1e-10)
