# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What a candidate explains beyond the nominal's own parameters: the profile fit (:class:`Profile`)."""
from __future__ import annotations

import numpy as np


class Profile:
    """Weighted least squares of the training residual against the nominal's own directions.

    A candidate's signature s is judged by ``min_d || W (r - s - J d) ||``: what it explains
    beyond moving the nominal's parameters (its weights, or its gain and offset), with Huber
    weights W from the nominal's residual so that a few samples the nominal cannot describe
    (the ringing after a drive switched on abruptly) weigh like the rest.

    Parameters
    ----------
    residual : ndarray, shape (n,)
        The recording minus the nominal's prediction over the first n samples.
    jacobian : ndarray, shape (n, p)
        The nominal's directions over those samples.
    weights : ndarray, shape (n,)
        Huber weights.
    rows : slice
        The samples fitted (the driven part of the training part).
    rcond : float
        Directions with a singular value below this fraction of the largest are not re-fitted.
    """

    def __init__(self, residual: np.ndarray, jacobian: np.ndarray, weights: np.ndarray, rows: slice = slice(None),
                 rcond: float = 1e-6):
        self.n = residual.shape[0]             # the length a signature must have
        self.rcond = rcond
        self.rows = rows
        self.r = residual[rows]
        self.sw = np.sqrt(weights[rows])
        jacobian = jacobian[rows]
        a = jacobian * self.sw[:, None]
        # Directions the training data hardly determine (near-collinear columns) are dropped, so
        # the re-fit cannot swing along them and extrapolate wildly into the held-out part.
        a = a / np.maximum(np.linalg.norm(a, axis=0), 1e-300)
        u, sv, vt = np.linalg.svd(a, full_matrices=False)
        keep = sv > rcond * max(float(sv[0]) if sv.size else 0.0, 1e-300)
        self.q = u[:, keep]
        self._pinv = (vt[keep].T / sv[keep]) @ u[:, keep].T
        self._col_scale = np.maximum(np.linalg.norm(jacobian * self.sw[:, None], axis=0), 1e-300)

    def residual(self, signature: np.ndarray) -> np.ndarray:
        """The weighted residual of the fitted rows with ``signature`` (shape (n,)) taken off and
        the nominal's directions projected out.
        """
        e = self.sw * (self.r - signature[self.rows])
        return e - self.q @ (self.q.T @ e)

    def coefficients(self, signature: np.ndarray) -> np.ndarray:
        """How far the nominal's parameters move beside ``signature``: d of ``min_d ||W (r - s - J d)||``."""
        return (self._pinv @ (self.sw * (self.r - signature[self.rows]))) / self._col_scale
