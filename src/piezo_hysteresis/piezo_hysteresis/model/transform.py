# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Parameter transformation to the inverse operators (paper Sec. 3, ERRATA item 2).

The transformation is an involution: applied to its own output it returns the original
parameters. It maps a Prandtl-Ishlinskii operator with weights ``w`` and thresholds ``r``
to the operator that inverts it. With partial sums ``W_i = sum_{j<=i} w_j``:

- ``w'_0 = 1 / w_0``, ``w'_i = -w_i / (W_i W_{i-1})`` (note the minus sign);
- ``r'_i = sum_{j<=i} w_j (r_i - r_j)``.

The superposition operator (Sec. 3.2) is the same map on each side of its centre.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError


def _invert_one_sided(weights: np.ndarray, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Sec. 3.1 map for thresholds ``0 = r_0 < r_1 < ...`` (also used per side in 3.2)."""
    w = np.asarray(weights, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)
    partial = np.cumsum(w)
    if np.any(partial <= 0):
        i = int(np.flatnonzero(partial <= 0)[0])
        raise ModelError(f"not invertible: partial weight sum {partial[i]!r} <= 0 at index {i}")
    w_inv = np.empty_like(w)
    w_inv[0] = 1.0 / w[0]
    w_inv[1:] = -w[1:] / (partial[1:] * partial[:-1])
    # r'_i = W_i r_i - sum_{j<=i} w_j r_j
    r_inv = partial * r - np.cumsum(w * r)
    r_inv[0] = 0.0
    return w_inv, r_inv


def invert_play_parameters(weights: np.ndarray, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights and thresholds ``(w'_H, r'_H)`` of the inverse play operator, Sec. 3.1.

    Parameters
    ----------
    weights : ndarray, shape (n+1,)
        w_H with w_H0 > 0 and all partial sums positive.
    thresholds : ndarray, shape (n+1,)
        r_H, r_H0 = 0, increasing.

    Returns
    -------
    (ndarray, ndarray), shapes (n+1,), (n+1,)
    """
    return _invert_one_sided(weights, thresholds)


def invert_superposition_parameters(weights: np.ndarray, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights and thresholds ``(w'_S, r'_S)`` of the inverse superposition operator, Sec. 3.2.

    Parameters
    ----------
    weights : ndarray, shape (2l+1,)
        w_S ordered by ascending threshold, centre weight w_S0 at index l.
    thresholds : ndarray, shape (2l+1,)
        r_S ascending, 0 at index l.

    Returns
    -------
    (ndarray, ndarray), shapes (2l+1,), (2l+1,)
        Same ordering; the inverse thresholds live in the other domain.
    """
    w = np.asarray(weights, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)
    centre = w.shape[0] // 2
    w_pos, r_pos = _invert_one_sided(w[centre:], r[centre:])
    # Mirror the negative side: (w_0, w_-1, ..., w_-l) on thresholds (0, |r_-1|, ..., |r_-l|).
    w_neg, r_neg = _invert_one_sided(w[centre::-1], -r[centre::-1])
    w_inv = np.concatenate([w_neg[:0:-1], w_pos])
    r_inv = np.concatenate([-r_neg[:0:-1], r_pos])
    return w_inv, r_inv


def play_state_matrix(weights: np.ndarray) -> np.ndarray:
    """Matrix ``T`` with ``z' = T z``: inverse-play states from play states, Sec. 3.1.

    ``z'_i = (sum_{j<=i} w_j) z_i + sum_{j>i} w_j z_j``. Because the play states ``z`` depend
    only on the input history and the thresholds, not on the weights, carrying ``z`` and
    mapping it through ``T`` of the current weights lets weights change between samples
    without resetting the inverse operator.

    Parameters
    ----------
    weights : ndarray, shape (n+1,)
        w_H.

    Returns
    -------
    ndarray, shape (n+1, n+1)
        Upper-triangular.
    """
    w = np.asarray(weights, dtype=np.float64)
    n = w.shape[0]
    t = np.triu(np.broadcast_to(w, (n, n)), k=1)
    t[np.diag_indices(n)] = np.cumsum(w)
    return t


def invert_play_states(weights: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Initial states ``z'_H0`` of the inverse play operator from ``z_H0``, Sec. 3.1."""
    return play_state_matrix(weights) @ np.asarray(states, dtype=np.float64)
