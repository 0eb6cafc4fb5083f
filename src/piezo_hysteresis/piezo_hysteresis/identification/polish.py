# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Exact, deterministic polish of a QP solution on its active set.

ProxQP's solution is accurate to its tolerance, and its last digits change from process to
process (its SIMD rounding follows where its buffers land in memory); the ill-conditioned
one-database QP amplifies that into percent-level differences. The polish replaces the
iterate by the exact minimiser of the QP restricted to the constraints active there:

    min 1/2 w^T H w + g^T w   s.t.   C_A w = l_A,

by the null-space method: a Householder QR of C_A^T gives an orthonormal basis Z of the
null space of C_A and a particular solution w_p; the reduced Hessian Z^T H Z is solved by
a pivoted Cholesky factorisation, for the minimum-norm minimiser when it is singular
(the one-database QP, whose weights are not all identifiable). Only the active set is
taken from the iterate -- a discrete choice that the iterate's last digits do not change
away from ties.

Determinism by construction: the linear algebra here is compiled loops in a fixed order
(:mod:`piezo_hysteresis._kernels`), never BLAS or LAPACK, whose kernels round differently
with the memory alignment of their operands (OpenBLAS' Phi^T Phi did). The same H, g, C, l
give the same bits in any process.

The result is checked (primal feasibility, multipliers of the active constraints >= 0,
stationarity); a failed check moves one constraint in or out of the active set and tries
again (a few steps of a primal active-set method). If that does not settle, the caller
keeps the raw iterate and says so.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezo_hysteresis import _kernels

#: Pivots of the reduced Hessian below this fraction of the largest are treated as zero
#: (directions the data do not determine: the minimum-norm solution sets them to 0).
RANK_TOLERANCE = 1e-12


# --------------------------------------------------------------- deterministic linear algebra
# Compiled loops in a fixed order (_kernels.py): the same bits at any memory address, and
# microseconds for these small matrices where numpy's per-call cost made milliseconds.
def _c(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)   # one compiled variant per kernel


def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``a @ x``, each row summed in order."""
    return _kernels.matvec(_c(a), _c(x))


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b``, each entry summed in order."""
    return _kernels.matmul(_c(a), _c(b))


def householder_qr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full QR of a (m, k) matrix, m >= k: Q (m, m) orthogonal, R (m, k) upper triangular."""
    return _kernels.householder_qr(_c(a))


def forward_substitution(low: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``low @ x = b`` for a lower-triangular matrix."""
    return _kernels.forward_substitution(_c(low), _c(b))


def back_substitution(up: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``up @ x = b`` for an upper-triangular matrix."""
    return _kernels.back_substitution(_c(up), _c(b))


def pivoted_cholesky(m: np.ndarray, tolerance: float = RANK_TOLERANCE) -> np.ndarray:
    """``G`` (n, r) with ``m = G G^T`` for a symmetric positive semi-definite ``m``; r its
    numerical rank (pivots below ``tolerance`` times the largest diagonal entry stop it).
    """
    return _kernels.pivoted_cholesky(_c(m), float(tolerance))


def cholesky(m: np.ndarray) -> np.ndarray:
    """Lower-triangular L with ``m = L L^T`` for a symmetric positive definite ``m``."""
    low = _kernels.cholesky(_c(m))
    if low.shape[0] != m.shape[0]:
        raise np.linalg.LinAlgError("matrix is not positive definite")
    return low


def min_norm_solve(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimum-norm solution of ``m x = b`` for a symmetric positive semi-definite ``m``
    (the pseudo-inverse solution): with m = G G^T, G of full column rank, x = G S^-2 G^T b
    where S = G^T G.
    """
    g = pivoted_cholesky(m)
    if g.shape[1] == 0:
        return np.zeros(m.shape[0])
    low = cholesky(matmul(g.T, g))

    def solve_s(c):
        return back_substitution(low.T, forward_substitution(low, c))

    return matvec(g, solve_s(solve_s(matvec(g.T, b))))


@dataclass(frozen=True)
class Polish:
    x: np.ndarray | None          # the polished solution (None if it failed)
    active: np.ndarray            # indices of the active constraints
    steps: int                    # active-set changes made
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.x is not None


@dataclass(frozen=True)
class _Face:
    """Factorisations of the QP restricted to one active set (independent of g and l); an
    empty array (zero columns) where there is nothing to factor. All C-contiguous.
    """

    y_basis: np.ndarray            # (n, k) orthonormal basis of range(C_A^T)
    z_basis: np.ndarray            # (n, n - k) orthonormal basis of null(C_A)
    r_k: np.ndarray                # (k, k) with C_A^T = Y R_k
    g_factor: np.ndarray           # (n - k, r) pivoted Cholesky factor G of the reduced Hessian Z^T H Z
    s_factor: np.ndarray           # (r, r) Cholesky factor of G^T G


def _face(H: np.ndarray, C: np.ndarray, active: np.ndarray):
    n = H.shape[0]
    A = C[active]
    k = A.shape[0]
    y_basis, r_k = np.zeros((n, 0)), np.zeros((0, 0))
    if k:
        q, r = householder_qr(A.T)                  # A^T = Q R: Q[:, :k] spans range(A^T)
        diag = np.abs(np.diag(r[:k, :k]))
        if k > n or np.min(diag) <= 1e-12 * max(1.0, float(np.max(diag))):
            return None
        y_basis, z_basis, r_k = _c(q[:, :k]), _c(q[:, k:]), _c(r[:k, :k])
    else:
        z_basis = np.eye(n)
    g_factor, s_factor = np.zeros((z_basis.shape[1], 0)), np.zeros((0, 0))
    if z_basis.shape[1]:
        reduced = matmul(z_basis.T, matmul(H, z_basis))
        g_factor = pivoted_cholesky(0.5 * (reduced + reduced.T))
        if g_factor.shape[1]:
            s_factor = cholesky(matmul(g_factor.T, g_factor))
    return _Face(y_basis, z_basis, r_k, g_factor, s_factor)


def _solve_on(face: _Face, H: np.ndarray, g: np.ndarray, lower_active: np.ndarray):
    """Minimiser on the face (minimum norm in the directions H leaves free) and the multipliers."""
    return _kernels.solve_on_face(face.y_basis, face.z_basis, face.r_k, face.g_factor, face.s_factor,
                                  _c(H), _c(g), _c(lower_active))


def solve_on_active_set(H: np.ndarray, g: np.ndarray, C: np.ndarray, lower: np.ndarray, active: np.ndarray,
                        cache: dict | None = None):
    """Minimiser of the QP with the ``active`` constraints as equalities, and their
    multipliers: (w, lam, "") or (None, None, reason). ``cache`` keeps the factorisations
    per active set for calls with the same H (proximal steps change only g).
    """
    key = tuple(int(i) for i in active)
    face = cache.get(key) if cache is not None else None
    if face is None:
        face = _face(H, C, active)
        if face is None:
            return None, None, "the active constraints are linearly dependent"
        if cache is not None:
            cache[key] = face
    w, lam = _solve_on(face, H, g, lower[active])
    return w, lam, ""


def polish(H: np.ndarray, g: np.ndarray, C: np.ndarray, lower: np.ndarray, x: np.ndarray,
           active_tol: float = 1e-7, feasibility_tol: float = 1e-10, max_steps: int = 20,
           cache: dict | None = None, tolerance_scale: np.ndarray | None = None) -> Polish:
    """Polish ``x`` for ``min 1/2 w^T H w + g^T w  s.t.  C w >= lower``.

    Parameters
    ----------
    H : ndarray, shape (n, n)
        Symmetric positive semi-definite.
    g : ndarray, shape (n,)
    C : ndarray, shape (m, n)
    lower : ndarray, shape (m,)
    x : ndarray, shape (n,)
        The solver's iterate; constraints with slack below ``active_tol`` times their
        tolerance scale form the starting active set; a slack below ``-feasibility_tol``
        times it is a violation.
    cache : dict, optional
        Factorisations by active set, reused by later calls with the same H and C.
    tolerance_scale : ndarray, shape (m,), optional
        The size a slack is measured against, per constraint (default max(1, |lower|)).

    Returns
    -------
    Polish
        ``x`` is None when no consistent active set was found (``message`` says why).
    """
    H, g, C, lower, x = (np.asarray(a, dtype=np.float64) for a in (H, g, C, lower, x))
    scale = np.maximum(1.0, np.abs(lower)) if tolerance_scale is None else np.asarray(tolerance_scale, dtype=np.float64)
    active = np.flatnonzero(matvec(C, x) - lower <= active_tol * scale)
    grad_scale = max(1.0, float(np.max(np.abs(g))), float(np.max(np.abs(H))))
    seen = set()
    for step in range(max_steps + 1):
        key = tuple(active.tolist())
        if key in seen:
            return Polish(None, active, step, "the active set cycles")
        seen.add(key)
        w, lam, why = solve_on_active_set(H, g, C, lower, active, cache)
        if w is None:
            return Polish(None, active, step, why)
        slack = matvec(C, w) - lower
        violated = np.flatnonzero(slack < -feasibility_tol * scale)
        if violated.size:                        # the face crosses a constraint: add the worst one
            worst = violated[int(np.argmin(slack[violated] / scale[violated]))]
            active = np.sort(np.append(active, worst))
            continue
        if lam.size and lam.min() < -1e-12 * grad_scale:     # a constraint pulling the wrong way: release it
            active = np.delete(active, int(np.argmin(lam)))
            continue
        residual = matvec(H, w) + g - (matvec(C[active].T, lam) if active.size else 0.0)
        if np.max(np.abs(residual)) > 1e-8 * grad_scale:
            return Polish(None, active, step, f"stationarity residual {np.max(np.abs(residual)):.3g}")
        return Polish(w, active, step)
    return Polish(None, active, max_steps, f"no consistent active set in {max_steps} steps")
