# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Forward model Γ of Eq. (5): y = S_δ[H_δ[x] + K_δ[x]].

On an operating range (ModelStructure): ``y = y_c + S[H[u] + K[u] + w_0]`` with
``u = x - x_c``; the paper's case has x_c = y_c = w_0 = 0.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import finite_vector
from piezo_hysteresis.model.structure import centred_input
from piezo_hysteresis.model.operators import creep_step, play_and_creep_batch, play_step, superposition_operators
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.weights import MPIWeights


def simulate(weights: MPIWeights, x: np.ndarray, state: OperatorState | None = None
             ) -> tuple[np.ndarray, OperatorState]:
    """Output of the MPI model for a whole input signal, Eq. (5) (batch form).

    Parameters
    ----------
    weights : MPIWeights
        Identified weights; the forward superposition (w_S, r_S) comes from Sec. 3.2.
    x : ndarray, shape (N,)
        Input x(k) [V].
    state : OperatorState, optional
        State before x(0); relaxed at 0 if omitted. Not modified.

    Returns
    -------
    y : ndarray, shape (N,)
        Model output y(k).
    final_state : OperatorState
        State after the signal, to continue with the next one.
    """
    s = weights.structure
    u = centred_input(s, finite_vector(x, "x"))
    st = (state or OperatorState.relaxed(s)).check(s)
    plays, creeps, play_final, creep_final = play_and_creep_batch(
        u, s.play_thresholds, s.creep_thresholds, s.creep_gains, st.play, st.creep)
    return output_from_operators(weights, plays, creeps), OperatorState(play_final, creep_final)


def output_from_operators(weights: MPIWeights, plays: np.ndarray, creeps: np.ndarray, fast: bool = False
                          ) -> np.ndarray:
    """``y = y_c + S[w_H^T H + w_K^T K + w_0]`` from precomputed operator outputs, Eq. (5); shape (N,).

    Parameters
    ----------
    plays : ndarray, shape (N, n_H)
        Play outputs on u = x - x_c.
    creeps : ndarray, shape (N, n_K)
    fast : bool
        BLAS products and S as a piecewise-linear interpolation (about 5 times faster, equal
        to rounding, but the rounding then depends on N). For fits; the simulation uses
        the default.
    """
    w_s, r_s = weights.forward_superposition()
    y_c = weights.structure.output_centre
    if fast:
        u = plays @ weights.play + creeps @ weights.creep + weights.offset
        # S is piecewise linear with kinks at r_S: interpolate between its values there,
        # with two far knots for the outer slopes.
        span = float(np.max(np.abs(u), initial=1.0)) + float(np.max(np.abs(r_s), initial=0.0))
        knots = np.concatenate([[-4 * span], np.sort(r_s), [4 * span]])
        values = (superposition_operators(knots, r_s) * w_s).sum(axis=1)
        return np.interp(u, knots, values) + y_c
    # Row-wise sums, not BLAS products: the rounding then does not depend on how many samples
    # are simulated together (the stage node gets chunks of 10, the offline loop of 1000).
    u = (plays * weights.play).sum(axis=1) + (creeps * weights.creep).sum(axis=1)
    if weights.offset:
        u += weights.offset
    y = (superposition_operators(u, r_s) * w_s).sum(axis=1)
    return y + y_c if y_c else y


class ForwardModel:
    """Stateful Γ, one sample at a time (the per-sample form of :func:`simulate`)."""

    def __init__(self, weights: MPIWeights, state: OperatorState | None = None):
        self.weights = weights.validate()
        self.state = (state or OperatorState.relaxed(weights.structure)).copy().check(weights.structure)
        self._w_s, self._r_s = weights.forward_superposition()

    def step(self, x: float) -> float:
        s = self.weights.structure
        u_in = x - s.input_centre
        creep_now = self.state.creep.mean(axis=1)
        self.state.play = play_step(u_in, self.state.play, s.play_thresholds)
        u = (self.state.play * self.weights.play).sum() + (creep_now * self.weights.creep).sum() + self.weights.offset
        self.state.creep = creep_step(u_in, self.state.creep, s.creep_thresholds, s.creep_gains)
        return float((superposition_operators(u, self._r_s) * self._w_s).sum()) + s.output_centre
