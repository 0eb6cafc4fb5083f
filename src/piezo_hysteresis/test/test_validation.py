# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Bad input raises a clear ModelError at the boundary."""
import numpy as np
import pytest
from conftest import STRUCTURE, random_weights

from piezo_hysteresis import ModelError, ModelStructure, MPIWeights, nrmse, paper_structure, simulate
from piezo_hysteresis.model.thresholds import creep_eigenvalues, superposition_thresholds

GOOD = dict(play_thresholds=[0.0, 1.0, 2.0], superposition_thresholds=[-1.0, 0.0, 1.0],
            creep_thresholds=[0.0, 1.0], creep_eigenvalues=[1000.0, 100.0], sample_time=1e-3)


@pytest.mark.parametrize("change, message", [
    (dict(play_thresholds=[0.0, 2.0, 1.0]), "strictly increasing"),
    (dict(play_thresholds=[0.5, 1.0]), "r_H0 = 0"),
    (dict(play_thresholds=[0.0, np.nan]), "non-finite"),
    (dict(play_thresholds=[[0.0, 1.0]]), "1-D"),
    (dict(superposition_thresholds=[-1.0, 0.0]), "odd count"),
    (dict(superposition_thresholds=[-1.0, 0.5, 1.0]), "0 at the centre"),
    (dict(creep_thresholds=[-1.0, 0.0]), ">= 0"),
    (dict(creep_eigenvalues=[100.0, 1000.0]), "decreasing"),
    (dict(creep_eigenvalues=[1000.0, -1.0]), "> 0"),
    (dict(sample_time=0.0), "sample time"),
    (dict(sample_time="fast"), "number"),
])
def test_bad_structure(change, message):
    with pytest.raises(ModelError, match=message):
        ModelStructure(**{**GOOD, **change})


def test_bad_weights(rng):
    w = random_weights(rng)
    with pytest.raises(ModelError, match="values"):
        MPIWeights(STRUCTURE, w.play[:-1], w.superposition, w.creep)
    with pytest.raises(ModelError, match="non-finite"):
        MPIWeights(STRUCTURE, w.play, np.full_like(w.superposition, np.inf), w.creep)
    negative_play = w.play.copy()
    negative_play[2] = -0.1
    with pytest.raises(ModelError, match="w_H2"):
        MPIWeights(STRUCTURE, negative_play, w.superposition, w.creep).validate()
    flat = w.superposition.copy()
    flat[STRUCTURE.superposition_centre + 1] = -flat[STRUCTURE.superposition_centre]
    with pytest.raises(ModelError, match="partial sum at k=1"):
        MPIWeights(STRUCTURE, w.play, flat, w.creep).validate()
    negative_creep = w.creep.copy()
    negative_creep[0] = -1.0
    bad = MPIWeights(STRUCTURE, w.play, w.superposition, negative_creep)
    with pytest.raises(ModelError, match="creep weight"):
        simulate(bad, np.zeros(3))
    with pytest.raises(ModelError, match="nominal gain"):
        MPIWeights.nominal(STRUCTURE, 0.0)


def test_bad_signals_and_thresholds(rng):
    w = random_weights(rng)
    with pytest.raises(ModelError, match="non-finite value at index 1"):
        simulate(w, np.array([0.0, np.nan, 1.0]))
    with pytest.raises(ModelError, match="y_min < y_max"):
        superposition_thresholds(3, 2.0, 0.5)
    with pytest.raises(ModelError, match="eigenvalue"):
        creep_eigenvalues(0, 1e-3)
    with pytest.raises(ModelError, match="must be odd"):
        paper_structure(1.0, -1.0, 1.0, 1e-3, n_superposition=4)
    with pytest.raises(ModelError, match="all-zero"):
        nrmse(np.zeros(3), np.ones(3))
    with pytest.raises(ModelError, match="3 values"):
        nrmse(np.ones(3), np.ones(4))


def test_structure_mismatch_is_described():
    a = ModelStructure(**GOOD)
    b = ModelStructure(**{**GOOD, "play_thresholds": [0.0, 1.0, 2.5]})
    assert a.mismatch(a) is None and a == ModelStructure(**GOOD)
    assert "play_thresholds" in a.mismatch(b) and a != b


def test_nrmse_per_block():
    from piezo_hysteresis.metrics import nrmse_per_block
    desired = np.array([0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    actual = desired + np.array([1.0, 0.0, 0.0, 0.0, 3.0, 0.0, 9.0])
    out = nrmse_per_block(desired, actual, 2)                 # the trailing partial block is left out
    assert out.shape == (3,) and np.isnan(out[0])            # all-zero desired block: undefined
    assert out[1] == 0.0 and out[2] == pytest.approx(3.0 / 5.0)
