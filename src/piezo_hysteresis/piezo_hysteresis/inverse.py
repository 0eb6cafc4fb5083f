"""Analytic inverse Γ⁻¹ of Eq. (6): the feedforward compensator's core."""
from __future__ import annotations

import numpy as np

from ._checks import ModelError, finite_scalar, finite_vector
from .operators import creep_step, play_step, superposition_operators
from .state import OperatorState
from .transform import play_state_matrix
from .weights import MPIWeights


class InverseModel:
    """Γ⁻¹ one sample at a time: ``x(k) = H⁻¹[S⁻¹[y_d(k)] - K_δ[x](k)]`` (Eq. 6, ERRATA item 6).

    The creep term depends on x only up to k-1, so each sample is explicit. The object
    keeps the *forward* operator state (play outputs and creep elements of x, see
    :class:`OperatorState`); inverse-play states are ``T(w_H) z_H`` (Sec. 3.1), computed
    from it every sample. Hence :meth:`set_weights` between two samples carries the state
    over: swapping in equal weights changes nothing, and swapping in new weights moves
    x only by what the new model asks for, never by a state reset.

    Parameters
    ----------
    weights : MPIWeights
        Valid weights (Kuhnen's constraints hold).
    state : OperatorState, optional
        Operator state before the first sample; relaxed at 0 if omitted.
    x_limits : (float, float), optional
        Inclusive command range [V]. The command is clipped into it and the state follows
        the clipped command, which is what the actuator receives.
    """

    def __init__(self, weights: MPIWeights, state: OperatorState | None = None,
                 x_limits: tuple[float, float] | None = None):
        self.structure = weights.structure
        self.state = (state or OperatorState.relaxed(self.structure)).copy().check(self.structure)
        self.x_limits = None
        if x_limits is not None:
            lo, hi = finite_scalar(x_limits[0], "x_min"), finite_scalar(x_limits[1], "x_max")
            if not lo < hi:
                raise ModelError(f"x limits need x_min < x_max, got {lo!r}, {hi!r}")
            self.x_limits = (lo, hi)
        self.clipped = False  # whether the last command was clipped
        # The command of the last sample; initially the input the relaxed state rests at.
        self.last_command = 0.0 if self.x_limits is None else min(max(0.0, self.x_limits[0]), self.x_limits[1])
        self.set_weights(weights)

    def set_weights(self, weights: MPIWeights) -> None:
        """Swap in new weights before the next sample; raises :class:`ModelError` if they do not fit."""
        problem = weights.structure.mismatch(self.structure)
        if problem is not None:
            raise ModelError(f"weights belong to another model structure: {problem}")
        weights.validate()
        w_inv, r_inv = weights.inverse_play()
        # All per-weight constants are prepared here, so the swap is one attribute write.
        self._constants = (play_state_matrix(weights.play), w_inv, r_inv,
                           np.array(weights.superposition), np.array(weights.creep))
        self.weights = weights

    def step(self, y_desired: float) -> float:
        """Command x(k) for the desired output y_d(k); advances the state."""
        t_matrix, w_inv, r_inv, w_sup, w_creep = self._constants
        s = self.structure
        v = superposition_operators(y_desired, s.superposition_thresholds) @ w_sup \
            - self.state.creep.mean(axis=1) @ w_creep
        q = t_matrix @ self.state.play
        x = float(w_inv @ np.maximum(v - r_inv, np.minimum(v + r_inv, q)))
        if self.x_limits is not None:
            clipped = min(max(x, self.x_limits[0]), self.x_limits[1])
            self.clipped = clipped != x
            x = clipped
        self.state.play = play_step(x, self.state.play, s.play_thresholds)
        self.state.creep = creep_step(x, self.state.creep, s.creep_thresholds, s.creep_gains)
        self.last_command = x
        return x

    def hold(self) -> float:
        """Repeat the previous command for one sample (advancing the creep state), and return it."""
        x = self.last_command
        s = self.structure
        self.state.play = play_step(x, self.state.play, s.play_thresholds)
        self.state.creep = creep_step(x, self.state.creep, s.creep_thresholds, s.creep_gains)
        return x

    def run(self, y_desired: np.ndarray) -> np.ndarray:
        """Commands for a whole desired signal, shape (N,) -> (N,)."""
        y_desired = finite_vector(y_desired, "y_d")
        return np.array([self.step(v) for v in y_desired.tolist()])


def invert(weights: MPIWeights, y_desired: np.ndarray, state: OperatorState | None = None) -> np.ndarray:
    """x = Γ⁻¹[y_d] for a whole signal from ``state`` (relaxed at 0 if omitted)."""
    return InverseModel(weights, state).run(y_desired)
