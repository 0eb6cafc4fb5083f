# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Regressor Φ of Eq. (8) and the per-database matrices A_i, b_i, c_i of Eq. (9)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_vector
from piezo_hysteresis.model.operators import play_and_creep_batch, superposition_operators
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure, centred_input, centred_output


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
    augmented, final_state = _augmented_regressor(structure, x, y, state)
    return augmented[:, :-1], final_state


def database_matrices(structure: ModelStructure, x: np.ndarray, y: np.ndarray, state: OperatorState | None = None
                      ) -> tuple["DatabaseMatrices", np.ndarray, OperatorState]:
    """The matrices A_i, b_i, c_i of one database (Eq. 9), its Φ and the state after it.

    One Gram matrix of the augmented regressor ``[Φ | u]`` gives all three (b_i and c_i are
    its last column), built where it is multiplied: the identifier's per-database step.

    Returns
    -------
    matrices : DatabaseMatrices
    phi : ndarray, shape (N, n_parameters)
        As :func:`regressor` returns it (a view into the augmented regressor).
    final_state : OperatorState
    """
    augmented, final_state = _augmented_regressor(structure, x, y, state)
    return DatabaseMatrices.from_augmented(augmented, structure.input_centre), augmented[:, :-1], final_state


def _augmented_regressor(structure, x, y, state):
    """``[Φ | u]``, shape (N, n_parameters + 1), C-contiguous at a 64-byte boundary."""
    u = centred_input(structure, finite_vector(x, "x"))
    y = finite_vector(y, "y", length=u.shape[0])
    st = (state or OperatorState.relaxed(structure)).check(structure)
    plays, creeps, play_final, creep_final = play_and_creep_batch(
        u, structure.play_thresholds, structure.creep_thresholds, structure.creep_gains, st.play, st.creep)
    n, n_s, n_k = structure.n_play - 1, structure.n_superposition, structure.n_creep
    out = _aligned_empty((u.shape[0], structure.n_parameters + 1))
    out[:, :n] = plays[:, 1:]
    sup = superposition_operators(centred_output(structure, y), structure.superposition_thresholds,
                                  out=out[:, n:n + n_s])
    np.negative(sup, out=sup)
    out[:, n + n_s:n + n_s + n_k] = creeps
    if structure.offset:
        out[:, -2] = 1.0
    out[:, -1] = u
    return out, OperatorState(play_final, creep_final)


def _aligned_empty(shape: tuple[int, ...], alignment: int = 64) -> np.ndarray:
    """C-contiguous float64 array whose data starts on an ``alignment``-byte boundary."""
    size = int(np.prod(shape))
    buffer = np.empty(size + alignment // 8)
    offset = (-buffer.ctypes.data % alignment) // 8
    return buffer[offset:offset + size].reshape(shape)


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
        phi = np.asarray(phi, dtype=np.float64)
        augmented = _aligned_empty((phi.shape[0], phi.shape[1] + 1))
        augmented[:, :-1] = phi
        augmented[:, -1] = u
        return cls.from_augmented(augmented, x_c)

    @classmethod
    def from_augmented(cls, augmented: np.ndarray, x_c: float = 0.0) -> "DatabaseMatrices":
        """From ``[Φ | u]`` (shape (N, p + 1), C-contiguous at a 64-byte boundary).

        ``[Φ | u]^T [Φ | u]`` holds A_i, b_i and c_i. OpenBLAS rounds its Gram matrix
        differently with the memory alignment of the operand (up to 1e-11 here), which the
        ill-conditioned one-database QP amplifies into different runs: at a fixed alignment
        the result is the same in every run.
        """
        if augmented.ctypes.data % 64 or not augmented.flags.c_contiguous:
            raise ValueError("the augmented regressor must be C-contiguous at a 64-byte boundary")
        gram = augmented.T @ augmented
        u = augmented[:, -1]
        return cls(A=gram[:-1, :-1].copy(), b=gram[:-1, -1].copy(), c=float(gram[-1, -1]),
                   n_samples=int(u.shape[0]), x_min=float(u.min()) + x_c if u.size else float("inf"),
                   x_max=float(u.max()) + x_c if u.size else float("-inf"))

    @property
    def finite(self) -> bool:
        """Every entry finite (data large enough to overflow the Gram matrix is not)."""
        return bool(np.all(np.isfinite(self.A)) and np.all(np.isfinite(self.b)) and np.isfinite(self.c))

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
