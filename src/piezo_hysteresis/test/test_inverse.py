# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest
from hypothesis import given

from piezo_hysteresis import (ForwardModel, InverseModel, MPIWeights, ModelError, OperatorState, invert, nrmse,
                              paper_structure, simulate)

from conftest import STRUCTURE, random_weights, seeds, signals


@given(seed=seeds, y_d=signals)
def test_forward_of_inverse_is_identity_with_creep(seed, y_d):
    w = random_weights(np.random.default_rng(seed))
    assert np.any(w.creep > 0)
    x = invert(w, y_d)
    y, _ = simulate(w, x)
    assert nrmse(y_d, y) <= 1e-10 if np.any(y_d) else np.max(np.abs(y)) < 1e-12


@given(seed=seeds, y_d=signals)
def test_forward_step_equals_batch(seed, y_d):
    w = random_weights(np.random.default_rng(seed))
    x = invert(w, y_d)
    y_batch, final = simulate(w, x)
    model = ForwardModel(w)
    y_step = np.array([model.step(v) for v in x])
    np.testing.assert_allclose(y_step, y_batch, rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.state.play, final.play, atol=1e-12)
    np.testing.assert_allclose(model.state.creep, final.creep, atol=1e-12)


def test_swapping_equal_weights_changes_nothing(rng):
    w = random_weights(rng)
    y_d = 3 * np.sin(np.linspace(0, 12, 2000))
    unswapped = InverseModel(w)
    reference = np.array([unswapped.step(v) for v in y_d])          # the same per-sample path
    np.testing.assert_allclose(reference, invert(w, y_d), rtol=0, atol=1e-12)   # the compiled one
    inv = InverseModel(w)
    x = []
    for k, v in enumerate(y_d):
        if k % 250 == 0:
            inv.set_weights(MPIWeights(STRUCTURE, w.play.copy(), w.superposition.copy(), w.creep.copy()))
        x.append(inv.step(v))
    np.testing.assert_array_equal(np.array(x), reference)


def test_swap_carries_state_so_x_does_not_jump(rng):
    """A 2 % weight change mid-run moves x by about 2 %, a state reset moves it by far more."""
    w_old = random_weights(rng)
    w_new = MPIWeights(STRUCTURE, w_old.play * [1.0, *([1.02] * (STRUCTURE.n_play - 1))],
                       w_old.superposition * 1.02, w_old.creep * 1.02)
    y_d = np.concatenate([3 * np.sin(np.linspace(0, 9, 1500)), np.full(500, 3 * np.sin(9))])
    inv = InverseModel(w_old)
    x_before = [inv.step(v) for v in y_d]
    x_old = x_before[-1]
    inv.set_weights(w_new)
    x_swapped = inv.step(y_d[-1])
    reset = InverseModel(w_new)                       # what a naive swap does: states from scratch
    x_reset = reset.step(y_d[-1])
    jump_carried = abs(x_swapped - x_old)
    jump_reset = abs(x_reset - x_old)
    assert jump_carried < 0.05 * abs(x_old)
    assert jump_reset > 5 * jump_carried


def test_inverse_state_is_forward_state(rng):
    """After Γ⁻¹ the state equals the forward model's state for the commands it produced."""
    w = random_weights(rng)
    y_d = 2 * np.sin(np.linspace(0, 20, 1500)) + 0.5
    inv = InverseModel(w)
    x = inv.run(y_d)
    _, fwd_state = simulate(w, x)
    np.testing.assert_allclose(inv.state.play, fwd_state.play, atol=1e-12)
    np.testing.assert_allclose(inv.state.creep, fwd_state.creep, atol=1e-12)


def test_command_limits_are_respected_and_state_follows_the_clipped_command(rng):
    w = random_weights(rng)
    y_d = 6 * np.sin(np.linspace(0, 10, 1000))
    inv = InverseModel(w, x_limits=(-1.0, 2.0))
    x = inv.run(y_d)
    assert x.min() >= -1.0 and x.max() <= 2.0
    assert np.isclose(x.min(), -1.0) and np.isclose(x.max(), 2.0)
    _, state = simulate(w, x)
    np.testing.assert_allclose(inv.state.play, state.play, atol=1e-12)


def test_inverse_rejects_bad_input(rng):
    w = random_weights(rng)
    with pytest.raises(ModelError, match="non-finite"):
        invert(w, np.array([0.0, np.nan]))
    with pytest.raises(ModelError, match="x_min < x_max"):
        InverseModel(w, x_limits=(1.0, 1.0))
    other = random_weights(rng, structure=paper_structure(5.0, -4.0, 4.0, 1e-3))
    with pytest.raises(ModelError, match="another model structure"):
        InverseModel(w).set_weights(other)
    with pytest.raises(ModelError, match="operator state"):
        InverseModel(w, OperatorState(np.zeros(2), np.zeros((1, 1))))


@given(seed=seeds)
def test_the_compiled_chunk_path_is_the_per_sample_recursion(seed):
    """command_chunk (the compensator's path, compiled) commands what step_superposed and
    hold do sample by sample, within 1e-12, through range and slew clipping and held samples,
    and leaves the same operator state.
    """
    rng = np.random.default_rng(seed)
    weights = random_weights(rng)
    per_sample = InverseModel(weights, x_limits=(-2.0, 2.0), max_step=0.05)
    chunked = InverseModel(weights, x_limits=(-2.0, 2.0), max_step=0.05)
    y_d = np.cumsum(rng.normal(0.0, 0.05, 3000))
    finite = rng.random(3000) > 0.01
    y_d[~finite] = np.nan
    z = np.zeros(3000)
    z[finite] = per_sample.superposed(y_d[finite])
    expected = np.array([per_sample.step_superposed(zk) if ok else per_sample.hold()
                         for zk, ok in zip(z.tolist(), finite.tolist())])
    got = np.concatenate([chunked.command_chunk(y_d[k:k + 10])[0] for k in range(0, 3000, 10)])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(chunked.state.play, per_sample.state.play, rtol=0, atol=1e-12)
    np.testing.assert_allclose(chunked.state.creep, per_sample.state.creep, rtol=0, atol=1e-12)
    assert chunked.last_command == got[-1]
