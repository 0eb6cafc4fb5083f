# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Regressor Φ of Eq. (8) and the per-database matrices A_i, b_i, c_i of Eq. (9)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_vector
from piezo_hysteresis.model.operators import play_and_creep_batch, superposition_operators
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure


def regressor(structure: ModelStructure, x: np.ndarray, y: np.ndarray, state: OperatorState | None = None
              ) -> tuple[np.ndarray, OperatorState]:
    """Φ[x(k), y(k)] = (H~_{r_H}[u], -S_{r'_S}[v], K_{r_K}[u][, 1]) of Eq. (8).

    With ``u = x - x_c`` and ``v = y - y_c`` (the operating range's centres; 0 in the
    paper) the model error is ``E(k) = u(k) + w^T Φ(k)`` (ERRATA item 4), linear in
    ``w = (w~_H, w'_S, w_K[, w_0])``. The last column, ones, exists with an offset weight.

    Parameters
    ----------
    structure : ModelStructure
    x : ndarray, shape (N,)
        Drive voltage [V].
    y : ndarray, shape (N,)
        Measured output.
    state : OperatorState, optional
        Operator state before x(0); relaxed at 0 if omitted. Not modified.

    Returns
    -------
    phi : ndarray, shape (N, n_parameters)
    final_state : OperatorState
        State after the signal (continue with the next database).
    """
    u = centred_input(structure, finite_vector(x, "x"))
    y = finite_vector(y, "y", length=u.shape[0])
    st = (state or OperatorState.relaxed(structure)).check(structure)
    plays, creeps, play_final, creep_final = play_and_creep_batch(
        u, structure.play_thresholds, structure.creep_thresholds, structure.creep_gains, st.play, st.creep)
    sup = superposition_operators(centred_output(structure, y), structure.superposition_thresholds)
    blocks = [plays[:, 1:], -sup, creeps]
    if structure.offset:
        blocks.append(np.ones((u.shape[0], 1)))
    phi = np.concatenate(blocks, axis=1)
    return phi, OperatorState(play_final, creep_final)


def centred_input(structure: ModelStructure, x: np.ndarray) -> np.ndarray:
    """``u = x - x_c``, what the play and creep operators see (``x`` itself when x_c = 0)."""
    return np.asarray(x, dtype=np.float64) - structure.input_centre


def centred_output(structure: ModelStructure, y: np.ndarray) -> np.ndarray:
    """``v = y - y_c``, what the inverse superposition sees (``y`` itself when y_c = 0)."""
    return np.asarray(y, dtype=np.float64) - structure.output_centre


def _aligned_copy(a: np.ndarray, alignment: int = 64) -> np.ndarray:
    """C-contiguous float64 copy of ``a`` whose data starts on an ``alignment``-byte boundary."""
    buffer = np.empty(a.size + alignment // 8)
    offset = (-buffer.ctypes.data % alignment) // 8
    out = buffer[offset:offset + a.size].reshape(a.shape)
    out[...] = a
    return out


@dataclass(frozen=True)
class DatabaseMatrices:
    """``A_i = sum Φ Φ^T``, ``b_i = sum u Φ``, ``c_i = sum u^2`` over one database (Eq. 9;
    u = x - x_c, the drive referred to the range's centre, x itself in the paper).

    Matrices of several databases add up (Eq. 9's recursion) with ``+``; ``x_min``/``x_max``
    are the drive's range over them [V] (what the data excited).
    """

    A: np.ndarray
    b: np.ndarray
    c: float
    n_samples: int
    x_min: float = float("inf")
    x_max: float = float("-inf")

    @classmethod
    def from_regressor(cls, phi: np.ndarray, u: np.ndarray, x_c: float = 0.0) -> "DatabaseMatrices":
        """From Φ (shape (N, p)) and the centred drive u (shape (N,)); ``x_c`` the input centre."""
        # OpenBLAS' Phi^T Phi rounds differently with the memory alignment of Phi (up to 1e-11
        # here), which the ill-conditioned one-database QP amplifies into different runs; a
        # copy at a fixed 64-byte alignment makes the result the same in every run.
        aligned = _aligned_copy(phi)
        u = np.asarray(u, dtype=np.float64)
        # b and c as sums along a fixed axis (no BLAS), which round the same at any address.
        return cls(A=aligned.T @ aligned, b=(phi * u[:, None]).sum(axis=0), c=float((u * u).sum()),
                   n_samples=int(u.shape[0]), x_min=float(u.min()) + x_c if u.size else float("inf"),
                   x_max=float(u.max()) + x_c if u.size else float("-inf"))

    @classmethod
    def zeros(cls, n_parameters: int) -> "DatabaseMatrices":
        return cls(np.zeros((n_parameters, n_parameters)), np.zeros(n_parameters), 0.0, 0)

    def __add__(self, other: "DatabaseMatrices") -> "DatabaseMatrices":
        if self.A.shape != other.A.shape:
            raise ModelError(f"cannot add database matrices of sizes {self.A.shape} and {other.A.shape}")
        return DatabaseMatrices(self.A + other.A, self.b + other.b, self.c + other.c, self.n_samples + other.n_samples,
                                min(self.x_min, other.x_min), max(self.x_max, other.x_max))

    def scaled(self, factor: float) -> "DatabaseMatrices":
        return DatabaseMatrices(self.A * factor, self.b * factor, self.c * factor, self.n_samples,
                                self.x_min, self.x_max)

    def cost(self, w: np.ndarray) -> float:
        """``1/2 w^T A w + b^T w + c/2`` = 1/2 sum E(k)^2 (Eq. 9), as row-wise sums (no BLAS:
        the same bits at any address, since decisions are taken on it).
        """
        w = np.asarray(w, dtype=np.float64)
        return float(0.5 * ((self.A * w).sum(axis=1) * w).sum() + (self.b * w).sum() + 0.5 * self.c)
