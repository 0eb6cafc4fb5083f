# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Output-error refinement of identified weights: fit y itself, not the equation error.

The paper's QP (Eq. 9) minimises the equation error ``E = u + w^T Φ`` in the input domain,
which is what the compensator needs and what makes the identification a convex QP. To
*predict* a recording the error that counts is the output error ``y - Γ[x]``. Starting
from the QP solution, this refines the same weights on the output error with scipy's
bounded least squares, under the same constraints (Kuhnen's, written as bounds on the play
and creep weights and on the inverse-superposition partial sums), so the refined model is
still invertible.

The loss is Huber's with the textbook constant 1.345 sigma (95 % efficiency under Gaussian
noise), sigma the robust (MAD) scale of the starting residual: samples the MPI cannot
describe -- the ringing after a drive switched on abruptly, a glitch -- then pull the
weights less than in least squares.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from piezo_hysteresis._checks import ModelError, finite_vector
from piezo_hysteresis.model.forward import output_from_operators
from piezo_hysteresis.model.operators import play_and_creep_batch
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import centred_input
from piezo_hysteresis.model.weights import DEFAULT_SLOPE_EPS, MPIWeights, superposition_partial_sums

#: Huber's constant for 95 % asymptotic efficiency at the normal distribution.
HUBER_K = 1.345


@dataclass(frozen=True)
class Refinement:
    weights: MPIWeights
    success: bool
    evaluations: int
    robust_scale: float     # sigma of the starting residual (MAD) [output unit]
    message: str = ""


def operator_outputs(structure, x: np.ndarray, state: OperatorState) -> tuple[np.ndarray, np.ndarray]:
    """Play and creep outputs of the whole drive from ``state``; shapes (N, n_H), (N, n_K)."""
    plays, creeps, _, _ = play_and_creep_batch(centred_input(structure, finite_vector(x, "x")),
                                               structure.play_thresholds, structure.creep_thresholds,
                                               structure.creep_gains, state.play, state.creep)
    return plays, creeps


def refinement_parameters(weights: MPIWeights) -> np.ndarray:
    """The refinement's parameters theta = (w~_H, partial sums of w'_S from the centre, w_K[, w_0]), shape (p,)."""
    s = weights.structure
    return np.concatenate([weights.play[1:], superposition_partial_sums(weights.superposition), weights.creep,
                           [weights.offset] if s.offset else []])


def weights_from_parameters(structure, theta: np.ndarray) -> MPIWeights:
    """theta = (w~_H, partial sums of w'_S from the centre, w_K[, w_0]) -> MPIWeights (inverse of the above)."""
    n, ns, nk, c = structure.n_play - 1, structure.n_superposition, structure.n_creep, structure.superposition_centre
    sums = theta[n:n + ns]
    sup = np.empty(ns)
    sup[c] = sums[c]
    sup[c + 1:] = np.diff(sums[c:])
    sup[:c] = np.diff(sums[:c + 1][::-1])[::-1]
    offset = float(theta[n + ns + nk]) if structure.offset else 0.0
    return MPIWeights(structure, np.concatenate([[1.0], theta[:n]]), sup, theta[n + ns:n + ns + nk], offset)


def refine_output_error(weights: MPIWeights, plays: np.ndarray, creeps: np.ndarray, y: np.ndarray,
                        fit_part: slice, slope_eps: float = DEFAULT_SLOPE_EPS, max_nfev: int = 200) -> Refinement:
    """Weights that minimise Huber's loss of the output error over ``fit_part``.

    Parameters
    ----------
    weights : MPIWeights
        Start (the QP solution); must satisfy Kuhnen's constraints.
    plays, creeps : ndarray, shapes (N, n_H), (N, n_K)
        Operator outputs of the drive (:func:`operator_outputs`), which do not depend on the
        weights: each evaluation is one pass of the superposition.
    y : ndarray, shape (N,)
        Measured output.
    fit_part : slice
        Samples whose error is minimised (the training part).
    slope_eps : float
        Lower bound of the inverse-superposition partial sums, relative to the nominal slope.

    Returns
    -------
    Refinement
        With the start weights unchanged if the refinement did not lower the loss.
    """
    s = weights.structure
    weights.validate()
    y = finite_vector(y, "y", length=plays.shape[0])
    n, ns, nk = s.n_play - 1, s.n_superposition, s.n_creep
    theta0 = refinement_parameters(weights)
    lower = np.concatenate([np.zeros(n), np.full(ns, slope_eps * s.nominal_slope), np.zeros(nk),
                            [-np.inf] if s.offset else []])
    # Strictly inside the bounds (least_squares requires it); the move is below solver accuracy.
    finite = np.isfinite(lower)
    theta0[finite] = np.maximum(theta0[finite], lower[finite] + 1e-12 * np.maximum(1.0, np.abs(lower[finite])))
    plays_fit, creeps_fit, y_fit = plays[fit_part], creeps[fit_part], y[fit_part]
    if y_fit.shape[0] <= theta0.shape[0]:
        raise ModelError(f"output-error refinement needs more than {theta0.shape[0]} samples, got {y_fit.shape[0]}")

    def residual(theta):
        return output_from_operators(weights_from_parameters(s, theta), plays_fit, creeps_fit, fast=True) - y_fit

    def jacobian(theta):
        return output_jacobian(s, theta, plays_fit, creeps_fit)

    r0 = residual(theta0)
    sigma = float(1.4826 * np.median(np.abs(r0 - np.median(r0))))
    if not sigma > 0:
        return Refinement(weights, False, 1, sigma, "the starting residual is zero: nothing to refine")
    sol = least_squares(residual, theta0, jac=jacobian, bounds=(lower, np.full_like(theta0, np.inf)),
                        loss="huber", f_scale=HUBER_K * sigma, x_scale="jac", max_nfev=max_nfev)
    refined = weights_from_parameters(s, sol.x)
    if refined.violations(slope_eps) or sol.cost >= _huber_cost(r0, HUBER_K * sigma):
        return Refinement(weights, False, int(sol.nfev), sigma, "refinement did not improve: kept the QP weights")
    return Refinement(refined, bool(sol.success), int(sol.nfev), sigma, str(sol.message))


def output_jacobian(structure, theta: np.ndarray, plays: np.ndarray, creeps: np.ndarray) -> np.ndarray:
    """d y / d theta of ``y = y_c + S[u]``, ``u = H w_H + K w_K + w_0``, analytically; shape (N, p).

    theta = (w~_H, partial sums p of w'_S from the centre, w_K[, w_0]). With v = y - y_c the
    forward superposition S inverts S'_p, which is piecewise linear in v with slope p_k on
    segment k: dv/du = 1 / p_seg(v), and from S'_p(v) = u, dv/dp_k = -len_k(v) / p_seg(v),
    len_k(v) the part of segment k between 0 and v (signed on the negative side).
    """
    s = structure
    n, ns, nk, c = s.n_play - 1, s.n_superposition, s.n_creep, s.superposition_centre
    w = weights_from_parameters(s, theta)
    v = output_from_operators(w, plays, creeps, fast=True) - s.output_centre
    sums = theta[n:n + ns]
    r = s.superposition_thresholds
    pos = np.concatenate([r[c:], [np.inf]])                 # 0, r_1, ..., r_l, inf
    neg = np.concatenate([-r[c::-1], [np.inf]])             # 0, |r_-1|, ..., |r_-l|, inf
    a = np.abs(v)
    positive = v >= 0
    seg_pos = np.clip(np.searchsorted(pos, a, side="right") - 1, 0, c)
    seg_neg = np.clip(np.searchsorted(neg, a, side="right") - 1, 0, c)
    slope = np.where(positive, sums[c + seg_pos], sums[c - seg_neg])
    du = 1.0 / slope
    jac = np.empty((v.shape[0], theta.shape[0]))
    jac[:, :n] = plays[:, 1:] * du[:, None]
    jac[:, n + ns:n + ns + nk] = creeps * du[:, None]
    if s.offset:
        jac[:, -1] = du
    for k in range(c + 1):                                  # segments from the centre outwards
        length_pos = np.where(positive, np.clip(a - pos[k], 0.0, pos[k + 1] - pos[k]), 0.0)
        length_neg = np.where(~positive, np.clip(a - neg[k], 0.0, neg[k + 1] - neg[k]), 0.0)
        # v >= 0: S'(v) = sum p_{c+k} len_k(v); v < 0: S'(v) = -sum p_{c-k} len_k(-v)
        if k == 0:
            jac[:, n + c] = (-length_pos + length_neg) * du
        else:
            jac[:, n + c + k] = -length_pos * du
            jac[:, n + c - k] = length_neg * du
    return jac


def _huber_cost(r: np.ndarray, scale: float) -> float:
    """scipy's ``cost`` for loss='huber': 0.5 * scale^2 * sum rho((r/scale)^2)."""
    z = (r / scale) ** 2
    rho = np.where(z <= 1, z, 2 * np.sqrt(z) - 1)
    return float(0.5 * scale**2 * rho.sum())
