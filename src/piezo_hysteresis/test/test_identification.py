# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest
from conftest import random_weights, segments_signal
from hypothesis import given, settings
from hypothesis import strategies as st

from piezo_hysteresis import ModelError, RecursiveIdentifier, invert, nrmse, paper_structure, simulate
from piezo_hysteresis.identification.constraints import kuhnen_constraints
from piezo_hysteresis.identification.qp import Status
from piezo_hysteresis.model.weights import superposition_partial_sums

# Thresholds matched to the excursion of the data, so every weight is identifiable.
STRUCTURE = paper_structure(max_abs_input=2.0, y_min=-2.0, y_max=2.0, sample_time=1e-3,
                            n_play=6, n_superposition=7, n_creep=4, n_eigenvalues=4)


def pick_and_place(rng, n_samples):
    segs = [(rng.uniform(-3.5, 3.5), int(rng.integers(50, 400)), int(rng.integers(0, 300))) for _ in range(400)]
    return segments_signal(segs)[:n_samples]


@pytest.fixture(scope="module")
def plant_data():
    rng = np.random.default_rng(7)
    w_true = random_weights(rng, STRUCTURE)
    x = invert(w_true, pick_and_place(rng, 32_000))
    y, _ = simulate(w_true, x)
    return w_true, x, y


def identify(x, y, n_databases, window, n_k=1000):
    ident = RecursiveIdentifier(STRUCTURE, window)
    results = [ident.add_database(x[i * n_k:(i + 1) * n_k], y[i * n_k:(i + 1) * n_k], i * n_k)
               for i in range(n_databases)]
    return ident, results


def test_noise_free_identification_reproduces_the_output(plant_data):
    w_true, x, y = plant_data
    ident, results = identify(x[:8000], y[:8000], 8, window=7)
    assert all(r.ok for r in results)
    y_hat, _ = simulate(ident.weights_, x)           # includes 24 000 samples no fit has seen
    assert nrmse(y, y_hat) <= 1e-6
    assert ident.weights_.max_abs_difference(w_true) < 1e-6


def test_weights_converge_with_sensor_noise(plant_data):
    w_true, x, y = plant_data
    noisy = y + 0.02 * np.random.default_rng(1).standard_normal(y.shape)   # 0.6 % of the range
    ident, results = identify(x, noisy, 32, window=32)
    held_out = slice(16_000, None)
    errors, weights = {}, {}
    for n in (2, 4, 16, 32):
        w = results[n - 1].weights
        weights[n] = w.vector
        y_hat, _ = simulate(w, x)
        errors[n] = nrmse(y[held_out], y_hat[held_out])
    assert errors[16] < 0.3 * errors[2]
    assert errors[32] <= errors[16] * 1.05
    assert np.linalg.norm(weights[32] - weights[16]) < np.linalg.norm(weights[4] - weights[2])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), amplitude=st.floats(0.01, 3.0), dwell=st.integers(0, 900))
def test_every_solution_satisfies_the_constraints_and_is_invertible(seed, amplitude, dwell):
    """Also for databases that barely excite the hysteresis: small moves, long dwells."""
    rng = np.random.default_rng(seed)
    w_true = random_weights(rng, STRUCTURE)
    segs = [(rng.uniform(-amplitude, amplitude), int(rng.integers(20, 200)), dwell) for _ in range(30)]
    y_d = segments_signal(segs)[:3000]
    x = invert(w_true, y_d)
    y, _ = simulate(w_true, x)
    y = y + 1e-3 * rng.standard_normal(y.shape)
    ident = RecursiveIdentifier(STRUCTURE, window_size=2)
    C, lower = kuhnen_constraints(STRUCTURE, ident.slope_eps)
    for i in range(3):
        result = ident.add_database(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i * 1000)
        assert result.ok, result.message
        w = result.weights
        assert np.all(C @ w.vector >= lower - 1e-7)
        w_inv, _ = w.inverse_play()
        assert w_inv[0] > 0 and np.all(w_inv[1:] <= 1e-12)
        assert np.all(superposition_partial_sums(w.superposition) > 0)
        x_back = invert(w, y_d[:500])
        assert np.all(np.isfinite(x_back))


def test_bad_databases_raise_and_change_nothing(plant_data):
    _, x, y = plant_data
    ident, _ = identify(x, y, 2, window=3)
    before = (ident.n_databases_, ident.weights_, ident.window_matrices().A.copy())
    bad_y = y[2000:3000].copy()
    bad_y[10] = np.nan
    with pytest.raises(ModelError, match="non-finite"):
        ident.add_database(x[2000:3000], bad_y, 2000)
    with pytest.raises(ModelError, match="1000 values"):
        ident.add_database(x[2000:3000], y[2000:2999], 2000)
    with pytest.raises(ModelError, match="at least"):
        ident.add_database(x[2000:2005], y[2000:2005], 2000)
    # A finite reading no stage gives (a converter glitch): kept in the window it made the next
    # solve take 44 s of ProxQP iterations and every gate decision NaN.
    for where, value in (("y", 1e10), ("y", -1e300), ("x", 1e6)):
        data = {"x": x[2000:3000].copy(), "y": y[2000:3000].copy()}
        data[where][500] = value
        with pytest.raises(ModelError, match=rf"database {where}\[500\] = .* not a sample of this stage"):
            ident.add_database(data["x"], data["y"], 2000)
    assert ident.n_databases_ == before[0] and ident.weights_ is before[1]
    np.testing.assert_array_equal(ident.window_matrices().A, before[2])
    result = ident.add_database(x[2000:3000], y[2000:3000], 2000)
    assert result.ok and np.isfinite(result.cost)


def test_gap_between_databases_is_reported(plant_data):
    _, x, y = plant_data
    ident, _ = identify(x, y, 1, window=3)
    result = ident.add_database(x[5000:6000], y[5000:6000], 5000)
    assert "gap" in result.message and result.ok


def test_window_keeps_the_newest_databases(plant_data):
    _, x, y = plant_data
    ident, results = identify(x, y, 5, window=3)
    assert [r.window_size for r in results] == [1, 2, 3, 3, 3]
    assert ident.window_matrices().n_samples == 3000


def test_identifier_rejects_bad_settings():
    with pytest.raises(ModelError, match="N_t"):
        RecursiveIdentifier(STRUCTURE, 0)
    with pytest.raises(ModelError, match="slope_eps"):
        RecursiveIdentifier(STRUCTURE, 1, slope_eps=0.0)


def test_database_matrices_do_not_depend_on_memory_alignment(plant_data):
    """Same data at another address, same A_i to the bit (OpenBLAS' gram matrix alone is not)."""
    from piezo_hysteresis.identification.regressor import DatabaseMatrices, regressor
    _, x, y = plant_data
    phi, _ = regressor(STRUCTURE, x[:1000], y[:1000])
    reference = DatabaseMatrices.from_regressor(phi, x[:1000]).A
    for offset in range(1, 8):
        buffer = np.empty(phi.size + 8)
        shifted = buffer[offset:offset + phi.size].reshape(phi.shape)
        shifted[...] = phi
        np.testing.assert_array_equal(DatabaseMatrices.from_regressor(shifted, x[:1000]).A, reference)


def test_forgetting_factor_weights_older_databases(plant_data):
    _, x, y = plant_data
    hard, _ = identify(x, y, 3, window=3)
    ident = RecursiveIdentifier(STRUCTURE, 3, forgetting_factor=0.5)
    for i in range(3):
        ident.add_database(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i * 1000)
    parts = list(hard._window)
    expected = parts[2].A + 0.5 * parts[1].A + 0.25 * parts[0].A
    np.testing.assert_allclose(ident.window_matrices().A, expected, rtol=1e-12)


def test_weight_change_penalty_holds_the_weights_back(plant_data):
    _, x, y = plant_data
    free = RecursiveIdentifier(STRUCTURE, 1)
    held = RecursiveIdentifier(STRUCTURE, 1, weight_change_penalty=1e3)
    for ident in (free, held):
        ident.add_database(x[:1000], y[:1000], 0)
    w0 = held.weights_.vector.copy()
    for ident in (free, held):
        ident.add_database(x[1000:2000], y[1000:2000], 1000)
    assert np.linalg.norm(held.weights_.vector - w0) < 0.05 * np.linalg.norm(free.weights_.vector - w0)


def test_low_excitation_database_is_skipped(plant_data):
    _, x, y = plant_data
    ident = RecursiveIdentifier(STRUCTURE, 2, min_excitation=0.3)
    assert ident.add_database(x[:1000], y[:1000], 0).ok
    before = ident.weights_
    flat = np.full(1000, 0.2)
    result = ident.add_database(flat, y[1000:2000], 1000)
    assert result.status == Status.SKIPPED and "too little excitation" in result.message
    assert ident.weights_ is before and ident.window_matrices().n_samples == 1000


@pytest.mark.parametrize("option, value", [("forgetting_factor", 0.0), ("forgetting_factor", 1.5),
                                           ("weight_change_penalty", -1.0), ("min_excitation", 2.0)])
def test_bad_options_raise(option, value):
    with pytest.raises(ModelError, match=option):
        RecursiveIdentifier(STRUCTURE, 2, **{option: value})


def test_a_database_after_a_gap_starts_from_the_state_it_carries(plant_data):
    """With the compensator's state at the database start, a gap costs the identifier nothing."""
    from piezo_hysteresis.identification.regressor import regressor
    _, x, y = plant_data
    seen_all, _ = identify(x, y, 4, window=1)
    _, state_at_3000 = regressor(STRUCTURE, x[:3000], y[:3000])
    after_gap = RecursiveIdentifier(STRUCTURE, 1)
    after_gap.add_database(x[:1000], y[:1000], 0)
    result = after_gap.add_database(x[3000:4000], y[3000:4000], 3000, state_at_3000)
    assert "state from the database's" in result.message
    # Equal to the solver's tolerance (warm starts differ).
    np.testing.assert_allclose(after_gap.weights_.vector, seen_all.weights_.vector, rtol=1e-4, atol=1e-6)
    relaxed = RecursiveIdentifier(STRUCTURE, 1)
    relaxed.add_database(x[:1000], y[:1000], 0)
    assert "relaxed at x[0]" in relaxed.add_database(x[3000:4000], y[3000:4000], 3000).message
    print("relaxed after a gap: largest weight error",
          np.max(np.abs(relaxed.weights_.vector - seen_all.weights_.vector)))
    assert not np.allclose(relaxed.weights_.vector, seen_all.weights_.vector, rtol=1e-2, atol=1e-3)
    # A restarted identifier's first database may be mid-run: its state is used there too.
    restarted = RecursiveIdentifier(STRUCTURE, 1)
    restarted.add_database(x[3000:4000], y[3000:4000], 3000, state_at_3000)
    np.testing.assert_allclose(restarted.weights_.vector, seen_all.weights_.vector, rtol=1e-4, atol=1e-6)
