# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""A subset of the recovery matrix (``make blind-matrix``), and the rules behind its fixes.

The cells' effects are written by ``studies.blind_matrix`` with scipy's filters and the drives'
own formulas, not by the stage's effect code; the diagnosis sees only the two CSV files.
"""
import math

import numpy as np
import pytest

from piezo_diagnosis.api import diagnose
from piezo_diagnosis.profile import Profile
from piezo_diagnosis.statistics import difference_noise_floor
from piezo_diagnosis.studies.blind_matrix import make_cell, score_cell, write_cell

#: (effect, drive family, rate, seconds): one of each kind the matrix found wrong before
#: (a low-pass fitted 13 % low, a mode at its bound, a delay's fit, a silent case).
CELLS = [
    ("amplifier_bandwidth", "sine", 1000, 12.0),
    ("actuator_dynamics", "triangle", 1000, 12.0),
    ("amplifier_bandwidth", "multisine", 10000, 2.0),
    ("none", "steps", 1000, 12.0),
]


@pytest.mark.parametrize("effect,family,rate,seconds", CELLS)
def test_a_cell_of_the_recovery_matrix_is_named_alone_with_its_parameter(tmp_path, effect, family, rate, seconds):
    cell = make_cell(effect, family, rate, 0.002, seed=0, duration=seconds)
    truth = cell["truth"]
    if effect != "none":
        assert truth["ratio_to_noise"] >= 3.0, "the cell must show its effect above the noise to judge it"
    real, sim = write_cell(cell, tmp_path / "input")
    report = diagnose(real, sim, figures=False).to_dict()
    outcome = score_cell(truth, report)
    print(f"{effect} under {truth['drive_text']} at {rate} Hz: {outcome['outcome']}, truth {truth['params']}, "
          f"found {outcome['found']}, named {outcome['named']}")
    assert outcome["outcome"] == "right", outcome


def test_the_signature_scales_with_the_gain_the_refit_moves():
    """A simulation calibrated 8 % low (its spread was the low-passed recording's) and an effect
    that acts on it: with the gain's share in the signature the residual is zero, without it
    the profile leaves 8 % of the effect.
    """
    rng = np.random.default_rng(0)
    n = 4000
    v = np.cumsum(rng.standard_normal(n))
    effect = 0.2 * np.sin(np.arange(n) * 0.05) * np.abs(v).max() / 10
    g_calibrated, g_true = 0.92, 1.0
    y = g_true * (v + effect) + 0.3
    prediction = g_calibrated * v
    jacobian = np.column_stack([np.ones(n), v])
    signature = g_calibrated * effect                       # what an effect on the calibrated simulation adds
    plain = Profile(y - prediction, jacobian, np.ones(n))
    scaled = Profile(y - prediction, jacobian, np.ones(n), gain=(v, g_calibrated))
    assert scaled.scale(signature) == pytest.approx(g_true / g_calibrated, rel=1e-9)
    assert np.linalg.norm(scaled.residual(signature)) < 1e-9 * np.linalg.norm(y)
    left = np.linalg.norm(plain.residual(signature))
    assert left > 0.5 * (g_true - g_calibrated) * np.linalg.norm(effect - effect.mean())


def test_a_simulations_own_noise_is_read_from_its_differences_not_from_a_surrogates_error():
    rng = np.random.default_rng(1)
    t = np.arange(40_000) * 1e-4
    smooth = sum(2.7 * np.sin(2 * math.pi * f * t + p) for f, p in ((5, 0.1), (23, 1.0), (71, 2.0), (190, 3.0)))
    noise = 0.002 * rng.standard_normal(t.size)
    assert difference_noise_floor(smooth + noise, 5) == pytest.approx(0.002, rel=0.03)
    assert difference_noise_floor(smooth + noise, 3) == pytest.approx(0.002, rel=0.1)   # the 190 Hz line shows
    assert difference_noise_floor(smooth, 5) < 1e-4           # a simulator's output: no noise of its own
