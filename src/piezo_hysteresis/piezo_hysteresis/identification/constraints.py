# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Kuhnen's linear inequality constraints of the identification QP (ERRATA "constraints")."""
from __future__ import annotations

import numpy as np

from piezo_hysteresis.model.structure import ModelStructure


def kuhnen_constraints(structure: ModelStructure, slope_eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Constraints ``C w >= lower`` on ``w = (w~_H, w'_S, w_K[, w_0])``.

    Rows, in order:

    - ``w_Hi >= 0`` for i = 1..n (w_H0 = 1 is fixed by the parameterisation);
    - every partial sum of w'_S from the centre outwards ``>= slope_eps * s`` with ``s`` the
      structure's nominal slope (input over output half-span, so the bound is relative and
      unit-free): ``w'_S0``, ``sum_{j=0..i} w'_Sj`` (i = 1..l) and ``sum_{j=i..0} w'_Sj``
      (i = -l..-1), so the inverse superposition is strictly increasing; single outer
      weights may be negative;
    - ``w_Ki >= 0``.

    The offset weight w_0 is free.

    Returns
    -------
    C : ndarray, shape (n_constraints, n_parameters)
    lower : ndarray, shape (n_constraints,)
    """
    n = structure.n_play - 1
    n_s = structure.n_superposition
    n_k = structure.n_creep
    centre = structure.superposition_centre
    p = structure.n_parameters
    rows = []
    lower = []
    for i in range(n):
        row = np.zeros(p)
        row[i] = 1.0
        rows.append(row)
        lower.append(0.0)
    for k in range(n_s):
        row = np.zeros(p)
        lo, hi = (centre, k) if k >= centre else (k, centre)
        row[n + lo:n + hi + 1] = 1.0
        rows.append(row)
        lower.append(slope_eps * structure.nominal_slope)
    for i in range(n_k):
        row = np.zeros(p)
        row[n + n_s + i] = 1.0
        rows.append(row)
        lower.append(0.0)
    return np.array(rows).reshape(len(rows), p), np.array(lower)
