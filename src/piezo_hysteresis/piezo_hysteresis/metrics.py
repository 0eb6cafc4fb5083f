"""Error measures."""
from __future__ import annotations

import numpy as np

from ._checks import ModelError, finite_vector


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


def nrmse_per_block(desired: np.ndarray, actual: np.ndarray, block: int) -> np.ndarray:
    """Eq. (10) over each whole block of ``block`` samples (e.g. per database), shape (N // block,).

    NaN for a block whose desired signal is all zero (NRMSE undefined there).
    """
    out = []
    for start in range(0, (len(desired) // block) * block, block):
        part = slice(start, start + block)
        out.append(nrmse(desired[part], actual[part]) if np.any(desired[part]) else np.nan)
    return np.array(out)
