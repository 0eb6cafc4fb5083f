# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Elementary operators of the modified Prandtl-Ishlinskii model (paper Sec. 2).

Each operator comes as a stateful per-sample step and as a whole-signal batch form; the two
agree to rounding (tests check 1e-12; the creep pair bit for bit). Arrays follow numpy conventions: signals are
``(N,)``, operator banks are ``(N, n)`` with one column per threshold.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis import _kernels
from piezo_hysteresis._checks import ModelError

try:   # the clip ufunc itself: np.clip's Python wrapper costs more than the clipping here
    from numpy._core.umath import clip as clip_ufunc
except ImportError:  # pragma: no cover - other numpy layouts
    def clip_ufunc(a, lower, upper, out=None):
        return np.maximum(np.minimum(a, upper, out=out), lower, out=out)


# --------------------------------------------------------------------------- play (Eq. 1)
def play_step(x: float, state: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """One sample of a bank of play operators, Eq. (1).

    ``y(k) = max(x(k) - r, min(x(k) + r, y(k-1)))`` for every threshold ``r``.

    Parameters
    ----------
    x : float
        Input x(k).
    state : ndarray, shape (n,)
        Outputs y(k-1) of the operators.
    thresholds : ndarray, shape (n,)
        Thresholds r >= 0.

    Returns
    -------
    ndarray, shape (n,)
        Outputs y(k), which are also the next state.
    """
    return np.maximum(x - thresholds, np.minimum(x + thresholds, state))


def play_batch(x: np.ndarray, thresholds: np.ndarray, initial: np.ndarray | None = None) -> np.ndarray:
    """Play operators over a whole signal, Eq. (1).

    A compiled loop over the samples (_kernels.play_pass): the output is bit-identical to
    :func:`play_step` applied sample by sample (only selections of ``x(k) +- r`` occur), and
    its cost is linear in the length (the log-depth scan of clamp compositions this replaced
    made ceil(log2 N) passes over an (N, n) array).

    Parameters
    ----------
    x : ndarray, shape (N,)
        Input signal.
    thresholds : ndarray, shape (n,)
        Thresholds r >= 0.
    initial : ndarray, shape (n,), optional
        Operator outputs before x(0) (the paper's y_H0); zeros if omitted.

    Returns
    -------
    ndarray, shape (N, n)
        Operator outputs y(k) for k = 0..N-1; the last row is the state after the signal.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    r = np.ascontiguousarray(thresholds, dtype=np.float64)
    y0 = np.zeros_like(r) if initial is None else np.ascontiguousarray(initial, dtype=np.float64)
    if x.ndim != 1 or r.ndim != 1 or y0.shape != r.shape:
        raise ModelError(f"play_batch: x must be (N,), thresholds (n,), initial (n,); got {x.shape}, {r.shape}, "
                         f"{y0.shape}")
    return _kernels.play_pass(x, r, y0)


# ---------------------------------------------------------------- superposition (Eq. 3)
def superposition_operators(z: np.ndarray | float, thresholds: np.ndarray, out: np.ndarray | None = None
                            ) -> np.ndarray:
    """Elementary superposition operators S_r, Sec. 2.2 with ERRATA item 1.

    ``S_r(z) = max(z - r, 0)`` for r > 0, ``min(z - r, 0)`` for r < 0 and ``S_0(z) = z``.
    Stateless, so the per-sample and batch forms are the same function.

    Parameters
    ----------
    z : float or ndarray, shape (N,)
        Operator input.
    thresholds : ndarray, shape (2l+1,)
        Thresholds ascending, with 0 at the centre.
    out : ndarray, shape (N, 2l+1), optional
        Where to write the result (a slice of the regressor, say); may be strided.

    Returns
    -------
    ndarray, shape (2l+1,) for scalar z, else (N, 2l+1)
    """
    r = np.ascontiguousarray(thresholds, dtype=np.float64)
    zz = np.asarray(z, dtype=np.float64)
    if zz.ndim > 1 or r.ndim != 1:
        raise ModelError(f"superposition_operators: z must be a scalar or (N,), thresholds (n,); got {zz.shape}, "
                         f"{r.shape}")
    flat = np.ascontiguousarray(zz.reshape(-1))
    if out is None:
        out = np.empty((flat.shape[0], r.shape[0]))
    elif out.shape != (flat.shape[0], r.shape[0]):
        raise ModelError(f"superposition_operators: out must be {(flat.shape[0], r.shape[0])}, got {out.shape}")
    _kernels.superposition(flat, r, out)       # compiled: numpy's three passes cost 5x as much
    return out[0] if zz.ndim == 0 else out


# ------------------------------------------------------------------------ creep (Eq. 4)
def creep_gains(eigenvalues: np.ndarray, sample_time: float) -> np.ndarray:
    """Discrete gains ``1 - exp(-a T_s)`` of the creep elements, shape (m,)."""
    with np.errstate(over="ignore"):   # a T_s beyond float range: the gain's limit 1 is exact
        return -np.expm1(-np.asarray(eigenvalues, dtype=np.float64) * sample_time)


def dead_zone(u: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """``DZ_r(u) = max(u - r, min(u + r, 0))``: a play operator with state 0 (ERRATA item 3)."""
    return np.maximum(u - thresholds, np.minimum(u + thresholds, 0.0))


def creep_step(x: float, state: np.ndarray, thresholds: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """Advance every creep element by one sample (ERRATA item 3).

    ``y(k+1) = y(k) + (1 - exp(-a T_s)) DZ_r(x(k) - y(k))``.

    Parameters
    ----------
    x : float
        Input x(k).
    state : ndarray, shape (n_K, m)
        Element outputs y(k), one row per threshold, one column per eigenvalue.
    thresholds : ndarray, shape (n_K,)
    gains : ndarray, shape (m,)
        From :func:`creep_gains`.

    Returns
    -------
    ndarray, shape (n_K, m)
        Element outputs y(k+1).
    """
    new = np.array(state, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)[:, None]
    creep_advance(x, new, -r, r, np.asarray(gains, dtype=np.float64)[None, :], np.empty_like(new), np.empty_like(new))
    return new


def creep_advance(x: float, state: np.ndarray, lower: np.ndarray, upper: np.ndarray, gains: np.ndarray,
                  u: np.ndarray, clipped: np.ndarray) -> None:
    """:func:`creep_step` in place, allocating nothing (the per-sample path of Γ⁻¹).

    ``state += gains * DZ_r(x - state)`` with ``DZ_r(u) = u - clip(u, -r, r)``, which equals
    ``max(u - r, min(u + r, 0))`` bit for bit. ``lower`` = -r and ``upper`` = r and ``gains``
    broadcast against ``state``; ``u`` and ``clipped`` are scratch arrays shaped like it.
    """
    np.subtract(x, state, u)
    clip_ufunc(u, lower, upper, clipped)
    np.subtract(u, clipped, u)
    np.multiply(u, gains, u)
    np.add(state, u, state)


def creep_batch(x: np.ndarray, thresholds: np.ndarray, gains: np.ndarray,
                initial: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Creep operators K_r over a whole signal, Eq. (4) with ERRATA item 3.

    The creep operator with threshold r is the mean over the m eigenvalues of its
    elements. Its output at k depends on x up to k-1 only, which is what makes the inverse
    of Eq. (6) explicit. The dead zone makes the recursion nonlinear and non-associative
    in a fixed-size form, so this runs one vectorised update over all ``n_K * m`` elements
    per sample (bit-identical to :func:`creep_step`).

    Parameters
    ----------
    x : ndarray, shape (N,)
    thresholds : ndarray, shape (n_K,)
    gains : ndarray, shape (m,)
    initial : ndarray, shape (n_K, m), optional
        Element outputs at k = 0 (the paper's Y_K0); zeros if omitted.

    Returns
    -------
    outputs : ndarray, shape (N, n_K)
        K_r[x](k) for k = 0..N-1.
    final_state : ndarray, shape (n_K, m)
        Element outputs at k = N, to continue with the next signal.
    """
    x = np.asarray(x, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)
    g = np.asarray(gains, dtype=np.float64)
    state = _creep_initial(r, g, initial, "creep_batch")
    if x.shape[0] == 0 or g.shape[0] == 0:
        return np.zeros((x.shape[0], r.shape[0])), state
    history = _lagged_dead_zone_pass(x, np.repeat(r, g.shape[0]), np.tile(g, r.shape[0]), state.ravel())
    return _creep_means(history, 0, r.shape[0], g.shape[0]), history[-1].reshape(state.shape).copy()


def play_and_creep_batch(x: np.ndarray, play_thresholds: np.ndarray, creep_thresholds: np.ndarray,
                         gains: np.ndarray, play_initial: np.ndarray | None = None,
                         creep_initial: np.ndarray | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Play operators (Eq. 1) and creep operators (Eq. 4) over a whole signal in one pass.

    A play operator is the creep element with gain 1: ``y + (u - clip(u, -r, r))`` with
    ``u = x - y`` is ``max(x - r, min(x + r, y))`` up to rounding. The per-sample loop costs
    the same for 11 more elements, so this saves the separate play scan (the hot path of
    the regressor and of the forward model). The creep outputs are bit-identical to
    :func:`creep_batch`, the plays equal :func:`play_batch` to rounding (tests check 1e-12).

    Parameters
    ----------
    x : ndarray, shape (N,)
    play_thresholds : ndarray, shape (n_H,)
    creep_thresholds : ndarray, shape (n_K,)
    gains : ndarray, shape (m,)
    play_initial : ndarray, shape (n_H,), optional
        Play outputs before x(0); zeros if omitted.
    creep_initial : ndarray, shape (n_K, m), optional
        Creep element outputs at k = 0; zeros if omitted.

    Returns
    -------
    plays : ndarray, shape (N, n_H)
        H_r[x](k), including x(k).
    creeps : ndarray, shape (N, n_K)
        K_r[x](k), from x up to k-1.
    play_final : ndarray, shape (n_H,)
    creep_final : ndarray, shape (n_K, m)
    """
    x = np.asarray(x, dtype=np.float64)
    rp = np.asarray(play_thresholds, dtype=np.float64)
    rc = np.asarray(creep_thresholds, dtype=np.float64)
    g = np.asarray(gains, dtype=np.float64)
    n_h, n_k, m = rp.shape[0], rc.shape[0], g.shape[0]
    play0 = np.zeros(n_h) if play_initial is None else np.asarray(play_initial, dtype=np.float64)
    if x.ndim != 1 or rp.ndim != 1 or play0.shape != rp.shape:
        raise ModelError(f"play_and_creep_batch: x must be (N,), play thresholds (n,), play initial (n,); "
                         f"got {x.shape}, {rp.shape}, {play0.shape}")
    creep0 = _creep_initial(rc, g, creep_initial, "play_and_creep_batch")
    if x.shape[0] == 0:
        return np.zeros((0, n_h)), np.zeros((0, n_k)), play0.copy(), creep0
    history = _lagged_dead_zone_pass(x, np.concatenate([rp, np.repeat(rc, m)]),
                                     np.concatenate([np.ones(n_h), np.tile(g, n_k)]),
                                     np.concatenate([play0, creep0.ravel()]))
    creeps = _creep_means(history, n_h, n_k, m) if m else np.zeros((x.shape[0], n_k))
    return history[1:, :n_h].copy(), creeps, history[-1, :n_h].copy(), history[-1, n_h:].reshape(n_k, m).copy()


def _creep_initial(r, g, initial, caller):
    state = np.zeros((r.shape[0], g.shape[0])) if initial is None else np.array(initial, dtype=np.float64)
    if state.shape != (r.shape[0], g.shape[0]):
        raise ModelError(f"{caller}: initial creep state must be {(r.shape[0], g.shape[0])}, got {state.shape}")
    return state


def _lagged_dead_zone_pass(x, thresholds, gains, initial):
    """States of independent elements ``y(k+1) = y(k) + g DZ_r(x(k) - y(k))``; shape (N+1, n).

    Row k is the state before x(k), row N the final one. A compiled loop (_kernels.py; in
    numpy the per-sample calls cost 88 % of the identifier's step): ``u - clip(u, -r, r)`` in
    the same operation order as :func:`dead_zone` and :func:`creep_step`, so the creep
    elements match them bit for bit (tested).
    """
    return _kernels.lagged_dead_zone_pass(np.ascontiguousarray(x, dtype=np.float64),
                                          np.ascontiguousarray(thresholds, dtype=np.float64),
                                          np.ascontiguousarray(gains, dtype=np.float64),
                                          np.ascontiguousarray(initial, dtype=np.float64))


def _creep_means(history, first_column, n_k, m):
    """Mean over the m elements of each threshold in the history rows before each sample:
    (N+1, first_column + n_K * m) -> (N, n_K); compiled (_kernels.element_means), the bits of
    a sequential sum over the m elements divided by m.
    """
    return _kernels.element_means(history, first_column, history.shape[0] - 1, n_k, m)
