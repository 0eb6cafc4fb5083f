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
    gain : (ndarray, shape (n,), float), optional
        ``(v, g)``: the nominal is a simulation scaled by a calibrated gain g along v (its
        surrogate's output). The effects act on that scaled simulation, so a gain the re-fit
        moves by ``delta`` (the part of ``J d`` along v) scales their signatures by
        ``1 + delta / g`` too (:meth:`scale`): the gain was calibrated on a recording that holds
        the effect (a low-pass lowers the output's spread), and a signature at the calibrated
        gain left 0.9 mV of structure beside an exact 59 Hz low-pass under a 10 Hz triangle,
        which a slew limit then took.
    """

    def __init__(self, residual: np.ndarray, jacobian: np.ndarray, weights: np.ndarray, rows: slice = slice(None),
                 rcond: float = 1e-6, gain: tuple[np.ndarray, float] | None = None):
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
        self._gain = None
        if gain is not None and float(gain[1]) != 0.0:
            v = np.asarray(gain[0], dtype=np.float64)[rows]
            v = v - v.mean()
            vv = float(v @ v)
            if vv > 0:
                # delta(e) = <J d, v> / <v, v> with d = pinv e / scale: one row acting on e.
                self._gain = ((v / vv) @ jacobian / self._col_scale) @ self._pinv, float(gain[1])

    def scale(self, signature: np.ndarray) -> float:
        """The factor ``1 + c`` the signature is scaled by beside the gain the re-fit moves:
        the fixed point c = delta(r - (1 + c) s) / g, solved exactly (delta is linear).
        """
        if self._gain is None:
            return 1.0
        w, g = self._gain
        a = float(w @ (self.sw * self.r))
        b = float(w @ (self.sw * signature[self.rows]))
        return 1.0 + (a - b) / (g + b) if g + b != 0 else 1.0

    def residual(self, signature: np.ndarray) -> np.ndarray:
        """The weighted residual of the fitted rows with ``signature`` (shape (n,), times
        :meth:`scale`) taken off and the nominal's directions projected out.
        """
        e = self.sw * (self.r - self.scale(signature) * signature[self.rows])
        return e - self.q @ (self.q.T @ e)

    def coefficients(self, signature: np.ndarray) -> np.ndarray:
        """How far the nominal's parameters move beside ``signature`` (times :meth:`scale`):
        d of ``min_d ||W (r - s - J d)||``.
        """
        return (self._pinv @ (self.sw * (self.r - self.scale(signature) * signature[self.rows]))) / self._col_scale
