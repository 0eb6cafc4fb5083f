"""Elementary operators of the modified Prandtl-Ishlinskii model (paper Sec. 2).

Each operator comes as a stateful per-sample step and as a whole-signal batch form; the two
agree to rounding (tests check 1e-12). Arrays follow numpy conventions: signals are
``(N,)``, operator banks are ``(N, n)`` with one column per threshold.
"""
from __future__ import annotations

import numpy as np

from ._checks import ModelError, finite_vector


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
    """Play operators over a whole signal by a log-depth associative scan, Eq. (1).

    Each sample applies the clamp ``c_k(y) = max(lo_k, min(hi_k, y))`` with
    ``lo_k = x(k) - r`` and ``hi_k = x(k) + r``. Clamps compose into clamps:
    ``c_2(c_1(y))`` is the clamp with bounds ``(clip(lo_1, lo_2, hi_2), clip(hi_1, lo_2, hi_2))``.
    A Hillis-Steele inclusive scan therefore gives every prefix composition in
    ``ceil(log2 N)`` vectorised passes, and the output is the prefix applied to the
    initial state. Only selections of the values ``x(k) +- r`` occur, so the result is
    bit-identical to :func:`play_step` applied sample by sample.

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
    x = np.asarray(x, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)
    y0 = np.zeros_like(r) if initial is None else np.asarray(initial, dtype=np.float64)
    if x.ndim != 1 or r.ndim != 1 or y0.shape != r.shape:
        raise ModelError(f"play_batch: x must be (N,), thresholds (n,), initial (n,); got {x.shape}, {r.shape}, {y0.shape}")
    n_samples = x.shape[0]
    lo = x[:, None] - r[None, :]
    hi = x[:, None] + r[None, :]
    shift = 1
    while shift < n_samples:
        lo_cur, hi_cur = lo[shift:], hi[shift:]
        new_lo = np.minimum(np.maximum(lo[:-shift], lo_cur), hi_cur)
        new_hi = np.minimum(np.maximum(hi[:-shift], lo_cur), hi_cur)
        lo[shift:] = new_lo
        hi[shift:] = new_hi
        shift *= 2
    return np.maximum(lo, np.minimum(hi, y0[None, :]))


# ---------------------------------------------------------------- superposition (Eq. 3)
def superposition_operators(z: np.ndarray | float, thresholds: np.ndarray) -> np.ndarray:
    """Elementary superposition operators S_r, Sec. 2.2 with ERRATA item 1.

    ``S_r(z) = max(z - r, 0)`` for r > 0, ``min(z - r, 0)`` for r < 0 and ``S_0(z) = z``.
    Stateless, so the per-sample and batch forms are the same function.

    Parameters
    ----------
    z : float or ndarray, shape (N,)
        Operator input.
    thresholds : ndarray, shape (2l+1,)
        Thresholds ascending, with 0 at the centre.

    Returns
    -------
    ndarray, shape (2l+1,) for scalar z, else (N, 2l+1)
    """
    r = np.asarray(thresholds, dtype=np.float64)
    zz = np.asarray(z, dtype=np.float64)[..., None]
    diff = zz - r
    return np.where(r > 0, np.maximum(diff, 0.0), np.where(r < 0, np.minimum(diff, 0.0), diff))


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
    return state + gains[None, :] * dead_zone(x - state, thresholds[:, None])


def creep_batch(x: np.ndarray, thresholds: np.ndarray, gains: np.ndarray,
                initial: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Creep operators K_r over a whole signal, Eq. (4) with ERRATA item 3.

    The creep operator with threshold r is the mean over the m eigenvalues of its
    elements. Its output at k depends on x up to k-1 only, which is what makes the inverse
    of Eq. (6) explicit. The dead zone makes the recursion nonlinear and non-associative
    in a fixed-size form, so this runs one vectorised update over all ``n_K * m`` elements
    per sample.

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
    state = np.zeros((r.shape[0], g.shape[0])) if initial is None else np.array(initial, dtype=np.float64)
    if state.shape != (r.shape[0], g.shape[0]):
        raise ModelError(f"creep_batch: initial state must be {(r.shape[0], g.shape[0])}, got {state.shape}")
    if x.shape[0] == 0 or g.shape[0] == 0:
        return np.zeros((x.shape[0], r.shape[0])), state
    history = np.empty((x.shape[0], r.shape[0], g.shape[0]))
    r_col = r[:, None]
    g_row = g[None, :]
    for k, xk in enumerate(x.tolist()):
        history[k] = state
        u = xk - state
        state = state + g_row * np.maximum(u - r_col, np.minimum(u + r_col, 0.0))
    return history.mean(axis=2), state

