# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Compiled loops (numba) for the few places where numpy's per-call cost dominates.

Every kernel is a plain loop in a fixed order, compiled without ``fastmath``, so LLVM may
not reorder floating-point operations: the results are the same bits in every process,
whatever the memory alignment (BLAS and LAPACK kernels do not promise that; OpenBLAS'
Phi^T Phi did not). Nothing here calls BLAS (``np.dot`` in numba would). ``cache=True``
keeps the machine code beside the source, so only the first process compiles.
"""
from __future__ import annotations

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True)


@njit(**_JIT)
def matvec(a, x):
    """``a @ x`` for a (m, n) matrix, each row summed left to right."""
    m, n = a.shape
    out = np.zeros(m)
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += a[i, j] * x[j]
        out[i] = s
    return out


@njit(**_JIT)
def matmul(a, b):
    """``a @ b`` for (m, k) and (k, n) matrices, each entry summed over k in order."""
    m, k = a.shape
    n = b.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for j in range(n):
            s = 0.0
            for p in range(k):
                s += a[i, p] * b[p, j]
            out[i, j] = s
    return out


@njit(**_JIT)
def householder_qr(a):
    """Full QR of a (m, k) matrix, m >= k: Q (m, m) orthogonal, R (m, k) upper triangular."""
    r = a.copy()
    m, k = r.shape
    q = np.eye(m)
    v = np.zeros(m)
    for j in range(min(k, m - 1)):
        norm = 0.0
        for i in range(j, m):
            norm += r[i, j] * r[i, j]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        for i in range(m):
            v[i] = 0.0
        for i in range(j, m):
            v[i] = r[i, j]
        v[j] += norm if r[j, j] >= 0 else -norm
        vv = 0.0
        for i in range(j, m):
            vv += v[i] * v[i]
        vv = np.sqrt(vv)
        for i in range(j, m):
            v[i] /= vv
        for c in range(k):                       # R <- (I - 2 v v^T) R
            s = 0.0
            for i in range(j, m):
                s += v[i] * r[i, c]
            for i in range(j, m):
                r[i, c] -= 2.0 * v[i] * s
        for row in range(m):                     # Q <- Q (I - 2 v v^T)
            s = 0.0
            for i in range(j, m):
                s += q[row, i] * v[i]
            for i in range(j, m):
                q[row, i] -= 2.0 * s * v[i]
    return q, r


@njit(**_JIT)
def forward_substitution(low, b):
    """Solve ``low @ x = b`` for a lower-triangular (n, n) matrix."""
    n = b.shape[0]
    x = np.zeros(n)
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= low[i, j] * x[j]
        x[i] = s / low[i, i]
    return x


@njit(**_JIT)
def back_substitution(up, b):
    """Solve ``up @ x = b`` for an upper-triangular (n, n) matrix."""
    n = b.shape[0]
    x = np.zeros(n)
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= up[i, j] * x[j]
        x[i] = s / up[i, i]
    return x


@njit(**_JIT)
def pivoted_cholesky(m, tolerance):
    """``G`` (n, r) with ``m = G G^T`` for a symmetric positive semi-definite ``m``; r its
    numerical rank (pivots below ``tolerance`` times the largest diagonal entry stop it).
    """
    a = m.copy()
    n = a.shape[0]
    perm = np.arange(n)
    low = np.zeros((n, n))                       # rows in pivoted order
    top = 0.0
    for i in range(n):
        top = max(top, a[i, i])
    rank = 0
    for j in range(n):
        p = j
        for i in range(j + 1, n):
            if a[i, i] > a[p, p]:
                p = i
        if not a[p, p] > tolerance * top:
            break
        if p != j:
            for c in range(n):
                a[j, c], a[p, c] = a[p, c], a[j, c]
            for c in range(n):
                a[c, j], a[c, p] = a[c, p], a[c, j]
            for c in range(n):
                low[j, c], low[p, c] = low[p, c], low[j, c]
            perm[j], perm[p] = perm[p], perm[j]
        d = np.sqrt(a[j, j])
        for i in range(j, n):
            low[i, j] = a[i, j] / d
        for i in range(j, n):
            for c in range(j, n):
                a[i, c] -= low[i, j] * low[c, j]
        rank = j + 1
    g = np.zeros((n, rank))
    for i in range(n):
        for c in range(rank):
            g[perm[i], c] = low[i, c]
    return g


@njit(**_JIT)
def cholesky(m):
    """Lower-triangular L with ``m = L L^T``; a zero-size result if ``m`` is not positive definite."""
    a = m.copy()
    n = a.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        if not a[j, j] > 0:
            return np.zeros((0, 0))
        d = np.sqrt(a[j, j])
        for i in range(j, n):
            low[i, j] = a[i, j] / d
        for i in range(j, n):
            for c in range(j, n):
                a[i, c] -= low[i, j] * low[c, j]
    return low


@njit(**_JIT)
def lagged_dead_zone_pass(x, thresholds, gains, initial):
    """States of independent elements ``y(k+1) = y(k) + g (u - clip(u, -r, r))``, ``u = x(k) - y(k)``;
    shape (N+1, n): row k is the state before x(k). The arithmetic of operators.creep_step.
    """
    n_samples, n = x.shape[0], thresholds.shape[0]
    history = np.empty((n_samples + 1, n))
    history[0] = initial
    for k in range(n_samples):
        xk = x[k]
        for i in range(n):
            before = history[k, i]
            u = xk - before
            r = thresholds[i]
            clipped = min(max(u, -r), r)
            history[k + 1, i] = before + (u - clipped) * gains[i]
    return history


@njit(**_JIT)
def element_means(history, first_column, n_rows, n_k, m):
    """Mean over the m creep elements of each threshold, rows 0 .. n_rows - 1 of ``history``
    from column ``first_column`` on (elements by threshold, then eigenvalue); shape (n_rows, n_k).

    Summed in element order and divided by m, the arithmetic of numpy's column-by-column sum
    (same bits); a numpy version cost 4x the dead-zone pass itself in the diagnosis' fits.
    """
    out = np.empty((n_rows, n_k))
    for k in range(n_rows):
        for i in range(n_k):
            c = first_column + i * m
            total = history[k, c]
            for j in range(1, m):
                total += history[k, c + j]
            out[k, i] = total / m
    return out


@njit(**_JIT)
def _follow(t, q, u, play_r):
    """z' after the actuator received u (centred) from z' = q: T clip(T^-1 q, u - r, u + r)."""
    play = back_substitution(t, q)
    n = q.shape[0]
    for i in range(n):
        play[i] = max(u - play_r[i], min(u + play_r[i], play[i]))
    out = np.empty(n)
    for i in range(n):
        total = 0.0
        for j in range(i, n):           # T is upper-triangular
            total += t[i, j] * play[j]
        out[i] = total
    return out


@njit(**_JIT)
def inverse_steps(z, finite, q, creep, w_inv, r_inv, w_creep, t, play_r, creep_r, creep_g, x_c,
                  lo, hi, max_step, last):
    """Γ⁻¹ over a chunk (Eq. 6): the per-sample recursion of InverseModel.step_superposed and
    hold, compiled. ``z`` = S⁻¹[y_d] - w_0 per sample, shape (n,); ``finite[k]`` False holds
    the last command. ``q`` (inverse-play states z') and ``creep`` (elements, flat) are
    updated in place; ``lo``/``hi`` the command range (+-inf: none), ``max_step`` the slew
    limit per sample (inf: none), ``last`` the previous command. Returns (x, clipped, held,
    last).
    """
    n = z.shape[0]
    m = q.shape[0]
    x = np.empty(n)
    clipped = 0
    held = 0
    qn = np.empty(m)
    for k in range(n):
        if finite[k]:
            v = z[k]
            for i in range(creep.shape[0]):
                v -= w_creep[i] * creep[i]
            xv = x_c
            for i in range(m):
                qn[i] = min(max(q[i], v - r_inv[i]), v + r_inv[i])
                xv += w_inv[i] * qn[i]
            c = min(max(xv, last - max_step), last + max_step)
            c = min(max(c, lo), hi)
            if c != xv:
                clipped += 1
                xv = c
                q[:] = _follow(t, q, xv - x_c, play_r)
            else:
                q[:] = qn
        else:
            xv = last
            q[:] = _follow(t, q, xv - x_c, play_r)
            held += 1
        u_in = xv - x_c
        for i in range(creep.shape[0]):     # creep_advance: y += g (u - clip(u, -r, r)), u = x - y
            u = u_in - creep[i]
            creep[i] += (u - min(max(u, -creep_r[i]), creep_r[i])) * creep_g[i]
        last = xv
        x[k] = xv
    return x, clipped, held, last


@njit(**_JIT)
def superposed(y, finite, y_c, r_s, w_sup, w_offset):
    """``S⁻¹[y - y_c] - w_0`` per sample (Sec. 2.2, ERRATA item 1), summed in operator order.

    0 where ``finite`` is False. Shape (n,).
    """
    z = np.zeros(y.shape[0])
    for k in range(y.shape[0]):
        if not finite[k]:
            continue
        v = y[k] - y_c
        total = 0.0
        for j in range(r_s.shape[0]):
            d = v - r_s[j]
            if r_s[j] > 0.0:
                d = max(d, 0.0)
            elif r_s[j] < 0.0:
                d = min(d, 0.0)
            total += w_sup[j] * d
        z[k] = total - w_offset
    return z


@njit(**_JIT)
def inverse_chunk(y, y_c, r_s, w_sup, w_offset, q, creep, w_inv, r_inv, w_creep, t, play_r, creep_r,
                  creep_g, x_c, lo, hi, max_step, last):
    """Γ⁻¹ for desired samples y (non-finite: hold): :func:`superposed`, then :func:`inverse_steps`."""
    finite = np.isfinite(y)
    z = superposed(y, finite, y_c, r_s, w_sup, w_offset)
    return inverse_steps(z, finite, q, creep, w_inv, r_inv, w_creep, t, play_r, creep_r, creep_g, x_c,
                         lo, hi, max_step, last)


def warm_up() -> None:
    """Compile (or load from the cache) every kernel now, on tiny inputs: a node calls this
    before it subscribes, so the first database does not wait for the compiler.
    """
    a = np.eye(3) + 0.1
    v = np.ones(3)
    matvec(a, v)
    matmul(a, a)
    householder_qr(np.ones((3, 2)))
    forward_substitution(a, v)
    back_substitution(a, v)
    pivoted_cholesky(a @ a.T, 1e-12)
    cholesky(a @ a.T)
    lagged_dead_zone_pass(v, v, v, v)
    element_means(np.ones((2, 2)), 0, 1, 1, 2)
    inverse_steps(v, np.ones(3, dtype=np.bool_), v.copy(), v.copy(), v, v, v, a, v, v, v, 0.0, -1.0, 1.0, np.inf, 0.0)
    inverse_chunk(v, 0.0, v, v, 0.0, v.copy(), v.copy(), v, v, v, a, v, v, v, 0.0, -1.0, 1.0, np.inf, 0.0)
    play_pass(v, v, v)
    solve_on_face(np.eye(3)[:, :1].copy(), np.eye(3)[:, 1:].copy(), np.eye(1), np.eye(3)[:, 1:].copy(), np.eye(2),
                  a, v, v[:1])
    superposition(v, v, a)
    superposition(v, v, np.ones((3, 4))[:, 1:])   # the strided variant (a slice of the regressor)
    slew_limit(v, 1.0, 0.0)
    rate_dependent_play(v, v, 1.0, v, 0.0)


@njit(**_JIT)
def solve_on_face(y_basis, z_basis, r_k, g_factor, s_factor, h, g, lower_active):
    """Minimiser of ``1/2 w^T H w + g^T w`` on ``C_A w = l_A`` by the null-space method, and
    the multipliers; the factorisations of polish._face (empty arrays where it has none).

    ``C_A^T = Y R_k``; ``w = w_p + Z v`` with ``C_A w_p = l_A`` and v the minimum-norm
    solution of ``Z^T H Z v = -Z^T (H w_p + g)`` through ``Z^T H Z = G G^T``, ``G^T G = S S^T``
    (``v = G S^-T S^-1 S^-T S^-1 G^T rhs``); then ``R_k lam = Y^T (H w + g)``.
    """
    n = h.shape[0]
    if y_basis.shape[1]:
        w = matvec(y_basis, forward_substitution(r_k.T, lower_active))
    else:
        w = np.zeros(n)
    if g_factor.shape[1]:
        rhs = -matvec(z_basis.T, matvec(h, w) + g)
        c = matvec(g_factor.T, rhs)
        for _ in range(2):
            c = back_substitution(s_factor.T, forward_substitution(s_factor, c))
        w = w + matvec(z_basis, matvec(g_factor, c))
    grad = matvec(h, w) + g
    if y_basis.shape[1]:
        lam = back_substitution(r_k, matvec(y_basis.T, grad))
    else:
        lam = np.zeros(0)
    return w, lam


@njit(**_JIT)
def superposition(z, thresholds, out):
    """Superposition operators S_r(z(k)) into ``out`` (N, n), which may be a strided slice:
    ``max(z - r, 0)`` for r > 0, ``min(z - r, 0)`` for r < 0, ``z - r`` for r = 0 (Sec. 2.2).
    """
    n = thresholds.shape[0]
    for k in range(z.shape[0]):
        zk = z[k]
        for j in range(n):
            r = thresholds[j]
            d = zk - r
            if r > 0.0:
                d = max(d, 0.0)
            elif r < 0.0:
                d = min(d, 0.0)
            out[k, j] = d
    return out


@njit(**_JIT)
def slew_limit(u, step, last):
    """``v(k) = v(k-1) + clip(u(k) - v(k-1), -step, step)`` from v(-1) = last; returns (v, v[-1])."""
    out = np.empty(u.shape[0])
    for k in range(u.shape[0]):
        last += min(max(u[k] - last, -step), step)
        out[k] = last
    return out, last


@njit(**_JIT)
def rate_dependent_play(x, thresholds, rate_scale, state, last):
    """Play operators whose thresholds widen with the rate: r_i (1 + c |x(k) - x(k-1)|);
    returns (outputs (N, n), final state).
    """
    n_samples, n = x.shape[0], thresholds.shape[0]
    out = np.empty((n_samples, n))
    z = state.copy()
    prev = last
    for k in range(n_samples):
        xk = x[k]
        widen = 1.0 + abs(xk - prev) * rate_scale
        for i in range(n):
            width = thresholds[i] * widen
            z[i] = max(xk - width, min(xk + width, z[i]))
            out[k, i] = z[i]
        prev = xk
    return out, z


@njit(**_JIT)
def play_pass(x, thresholds, initial):
    """Play operators over a signal, one sample after the other (Eq. 1): outputs (N, n)."""
    n_samples, n = x.shape[0], thresholds.shape[0]
    out = np.empty((n_samples, n))
    z = initial.copy()
    for k in range(n_samples):
        xk = x[k]
        for i in range(n):
            z[i] = max(xk - thresholds[i], min(xk + thresholds[i], z[i]))
            out[k, i] = z[i]
    return out
