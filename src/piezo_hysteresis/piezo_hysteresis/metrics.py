# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Error measures."""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_vector


def nrmse(desired: np.ndarray, actual: np.ndarray) -> float:
    """``||y_d - y||_2 / ||y_d||_2``, Eq. (10).

    Parameters
    ----------
    desired, actual : ndarray, shape (N,)
    """
    d = finite_vector(desired, "desired signal", min_length=1)
    a = finite_vector(actual, "actual signal", length=d.shape[0])
    norm = np.linalg.norm(d)
    if norm == 0:
        raise ModelError("NRMSE is undefined for an all-zero desired signal")
    return float(np.linalg.norm(d - a) / norm)


def nrmse_centred(measured: np.ndarray, predicted: np.ndarray) -> float:
    """``||y - y_hat||_2 / ||y - mean(y)||_2``: Eq. (10) with the output's mean removed from
    the normaliser.

    Eq. (10) divides by ``||y||``, which depends on where the output's zero lies: the same
    fit of a sensor reading -123 ... -74 um scores several times better than of one reading
    about 0. This form is invariant to the output's offset and unit (a model fit to a
    recording scores the same in V, um or nm, with any sensor offset), so fits of different
    recordings compare. For an output about 0 the two agree closely.

    Parameters
    ----------
    measured, predicted : ndarray, shape (N,)
    """
    y = finite_vector(measured, "measured signal", min_length=2)
    p = finite_vector(predicted, "predicted signal", length=y.shape[0])
    spread = np.linalg.norm(y - y.mean())
    if spread == 0:
        raise ModelError("centred NRMSE is undefined for a constant measured signal")
    return float(np.linalg.norm(y - p) / spread)


def nrmse_per_block(desired: np.ndarray, actual: np.ndarray, block: int) -> np.ndarray:
    """Eq. (10) over each whole block of ``block`` samples (e.g. per database), shape (N // block,).

    NaN for a block whose desired signal is all zero (NRMSE undefined there).
    """
    out = []
    for start in range(0, (len(desired) // block) * block, block):
        part = slice(start, start + block)
        out.append(nrmse(desired[part], actual[part]) if np.any(desired[part]) else np.nan)
    return np.array(out)
