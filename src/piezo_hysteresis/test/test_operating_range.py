# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The model on any operating range: unipolar drives, outputs with offsets and in any unit."""
import numpy as np
import pytest
from conftest import random_weights, segments_signal
from hypothesis import given
from hypothesis import strategies as st

from piezo_hysteresis import (
    InverseModel,
    ModelError,
    MPIWeights,
    OperatorState,
    RecursiveIdentifier,
    invert,
    paper_structure,
    range_structure,
    simulate,
)
from piezo_hysteresis.identification.constraints import kuhnen_constraints
from piezo_hysteresis.model.structure import ModelStructure


def ranged(x_lo, x_span, y_lo, y_span, offset=True, n_play=6, n_sup=7, n_creep=4, m=4, unit="um"):
    return range_structure((x_lo, x_lo + x_span), (y_lo, y_lo + y_span), 1e-3, n_play=n_play,
                           n_superposition=n_sup, n_creep=n_creep, n_eigenvalues=m, output_unit=unit, offset=offset)


def ranged_weights(rng, structure, offset_weight=0.0):
    """Valid random weights in the structure's units: w'_S scaled by its nominal slope."""
    w = random_weights(rng, paper_structure(5.0, -4.0, 4.0, 1e-3, n_play=structure.n_play,
                                            n_superposition=structure.n_superposition, n_creep=structure.n_creep,
                                            n_eigenvalues=structure.n_eigenvalues))
    return MPIWeights(structure, w.play, w.superposition * structure.nominal_slope, w.creep,
                      offset_weight if structure.offset else 0.0).validate()


def drive_in(structure, rng, n=3000):
    """A pick-and-place drive over the structure's input range, starting at its lower end."""
    lo, hi = structure.input_range
    segs = [(rng.uniform(lo, hi), int(rng.integers(30, 300)), int(rng.integers(0, 200))) for _ in range(60)]
    x = segments_signal(segs)[:n]
    x[0] = lo
    return x


ranges = st.tuples(st.floats(-5.0, 200.0), st.floats(0.5, 300.0), st.floats(-500.0, 500.0), st.floats(1.0, 1000.0))


def test_the_paper_structure_is_the_symmetric_special_case():
    """Thresholds of the range form on +-3 V / +-3.3 V are the paper's (ERRATA "usual choices")."""
    s = range_structure((-3.0, 3.0), (-3.3, 3.3), 1e-3)
    np.testing.assert_array_equal(s.play_thresholds, np.arange(11) / 11 * 3.0)
    k = np.arange(1, 6) / 6
    np.testing.assert_array_equal(s.superposition_thresholds, np.concatenate([-3.3 * k[::-1], [0.0], 3.3 * k]))
    assert s.input_centre == 0.0 and s.output_centre == 0.0 and not s.offset
    assert s.mismatch(paper_structure(3.0, -3.3, 3.3, 1e-3)) is None


def test_a_unipolar_range_uses_every_play_operator():
    """Thresholds from the half-span: a 0-6 V drive moves every operator (max|x| would give
    thresholds up to 5.45 V, of which those above 3 V never reverse).
    """
    s = range_structure((0.0, 6.0), (0.4, 6.0), 1e-3)
    assert s.input_centre == 3.0 and s.play_thresholds[-1] < 3.0
    x = np.concatenate([np.linspace(0, 6, 500), np.linspace(6, 0, 500), np.linspace(0, 6, 500)])
    w = MPIWeights.nominal(s, 1.0)
    state = OperatorState.relaxed(s, 0.0)
    from piezo_hysteresis.model.operators import play_batch
    plays = play_batch(x - s.input_centre, s.play_thresholds, state.play)
    assert np.all(np.ptp(plays[500:], axis=0) > 0.5)     # every operator travels on the way back
    assert w.structure is s


@given(r=ranges, seed=st.integers(0, 2**32 - 1), offset_weight=st.floats(-2.0, 2.0))
def test_forward_of_inverse_is_identity_on_any_range(r, seed, offset_weight):
    rng = np.random.default_rng(seed)
    s = ranged(*r)
    w = ranged_weights(rng, s, offset_weight)
    y_lo, y_hi = s.output_range
    half = 0.5 * (y_hi - y_lo)
    segs = [(rng.uniform(-half, half), int(rng.integers(20, 200)), int(rng.integers(0, 100))) for _ in range(8)]
    y_d = s.output_centre + segments_signal(segs)       # moves about the centre, within the range
    x = invert(w, y_d)
    y, _ = simulate(w, x)
    assert np.max(np.abs(y - y_d)) <= 1e-10 * (y_hi - y_lo)


def test_identification_of_a_unipolar_model_with_an_offset_in_micrometres():
    """Noise-free data from a known MPI (drive 0-10 V, output -123 ... -74 um): the identified
    model reproduces it to 1e-6 and the weights to 1e-6.
    """
    rng = np.random.default_rng(3)
    s = ranged(0.0, 10.0, -123.0, 49.0)
    w_true = ranged_weights(rng, s, offset_weight=0.7)
    x = drive_in(s, rng, 12_000)
    state = OperatorState.relaxed(s, 0.0)
    y, _ = simulate(w_true, x, state)
    ident = RecursiveIdentifier(s, window_size=8)
    for i in range(8):
        result = ident.add_database(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i * 1000,
                                    state if i == 0 else None)
        assert result.ok, result.message
    y_hat, _ = simulate(ident.weights_, x, state)          # 4 000 samples no fit saw
    assert np.max(np.abs(y_hat - y)) <= 1e-6 * np.ptp(y)
    assert ident.weights_.max_abs_difference(w_true) < 1e-6
    assert ident.weights_.offset == pytest.approx(0.7, abs=1e-6)


def test_translating_the_drive_and_rescaling_the_output_changes_no_prediction():
    """The model is equivariant: x + c and a y + b give the same fit, mapped."""
    rng = np.random.default_rng(5)
    s = ranged(-2.0, 4.0, -1.0, 2.0)
    w = ranged_weights(rng, s, 0.1)
    x = drive_in(s, rng, 4000)
    y, _ = simulate(w, x, OperatorState.relaxed(s, x[0]))
    y = y + 1e-4 * rng.standard_normal(y.shape)
    predictions = []
    for c, a, b in ((0.0, 1.0, 0.0), (150.0, 10.0, -100.0), (3.0, 1e3, 5e4)):
        t = ranged(-2.0 + c, 4.0, a * -1.0 + b, a * 2.0)
        ident = RecursiveIdentifier(t, 1)
        xs, ys = x + c, a * y + b
        result = ident.add_database(xs[:3000], ys[:3000], 0, OperatorState.relaxed(t, xs[0]))
        assert result.ok, result.message
        p, _ = simulate(result.weights, xs, OperatorState.relaxed(t, xs[0]))
        predictions.append((p - b) / a)
    for p in predictions[1:]:
        np.testing.assert_allclose(p, predictions[0], atol=1e-7 * np.ptp(y))


def test_slope_bound_is_relative_to_the_output_unit():
    """The same model in um and in nm has the same constraints, scaled: a slope bound in
    absolute V per unit would make the nm model infeasible.
    """
    um = ranged(0.0, 10.0, 0.0, 50.0)
    nm = ranged(0.0, 10.0, 0.0, 50_000.0, unit="nm")
    C_um, lo_um = kuhnen_constraints(um, 1e-3)
    C_nm, lo_nm = kuhnen_constraints(nm, 1e-3)
    np.testing.assert_array_equal(C_um, C_nm)
    np.testing.assert_allclose(lo_nm * 1000, lo_um)
    w = ranged_weights(np.random.default_rng(1), nm)
    assert w.violations(1e-3) == []


def test_relaxed_state_of_a_drive_resting_below_the_centre():
    s = range_structure((0.0, 6.0), (0.0, 1.0), 1e-3, n_play=4, n_creep=2, n_eigenvalues=2)
    state = OperatorState.relaxed(s, 0.0)
    # u0 = -3: every operator below 3 V rests at u0 + r, as after a move down to rest.
    np.testing.assert_allclose(state.play, -3.0 + s.play_thresholds)
    np.testing.assert_array_equal(OperatorState.relaxed(s).play, np.zeros(4))


def test_the_inverse_starts_from_its_rest_input():
    s = ranged(0.0, 6.0, 10.0, 50.0)
    w = ranged_weights(np.random.default_rng(2), s)
    inv = InverseModel(w, x_limits=(-1.0, 7.5), max_step=0.5, rest_input=0.0)
    assert inv.last_command == 0.0
    assert inv.step(s.output_centre) == pytest.approx(0.5)   # slew-limited from the rest at 0 V


@pytest.mark.parametrize("change, message", [
    (dict(input_range=(1.0, 1.0)), "input range needs min < max"),
    (dict(output_range=(2.0, -1.0)), "output range needs min < max"),
    (dict(input_range=(0.0, np.nan)), "finite"),
    (dict(output_range=3.0), "two numbers"),
    (dict(offset="yes"), "true or false"),
])
def test_bad_ranges(change, message):
    base = dict(play_thresholds=[0.0, 1.0], superposition_thresholds=[-1.0, 0.0, 1.0], creep_thresholds=[0.0],
                creep_eigenvalues=[1000.0], sample_time=1e-3)
    with pytest.raises(ModelError, match=message):
        ModelStructure(**{**base, **change})


def test_structures_on_other_ranges_do_not_match():
    a = ranged(0.0, 6.0, 0.0, 10.0)
    assert "input_range" in a.mismatch(ranged(1.0, 6.0, 0.0, 10.0))
    assert "output_range" in a.mismatch(ranged(0.0, 6.0, 5.0, 10.0))
    assert "offset" in a.mismatch(ranged(0.0, 6.0, 0.0, 10.0, offset=False))
    assert "unit" in a.mismatch(ranged(0.0, 6.0, 0.0, 10.0, unit="nm"))
    with pytest.raises(ModelError, match="has none"):
        MPIWeights(ranged(0.0, 6.0, 0.0, 10.0, offset=False), np.ones(6), np.ones(7), np.zeros(4), 0.5)
