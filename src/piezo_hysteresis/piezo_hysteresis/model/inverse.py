# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Analytic inverse Γ⁻¹ of Eq. (6): the feedforward compensator's core."""
from __future__ import annotations

import numpy as np

from piezo_hysteresis import _kernels
from piezo_hysteresis._checks import ModelError, finite_scalar, finite_vector
from piezo_hysteresis.model.operators import clip_ufunc, creep_advance
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.transform import play_state_matrix
from piezo_hysteresis.model.weights import MPIWeights


class InverseModel:
    """Γ⁻¹ one sample at a time: ``x(k) = H⁻¹[S⁻¹[y_d(k)] - K_δ[x](k)]`` (Eq. 6, ERRATA item 6).

    The creep term depends on x only up to k-1, so each sample is explicit. Per sample the
    object advances the inverse-play states ``z'`` and the creep elements. The *forward*
    play states ``z_H`` (functions of the x history and the thresholds alone) follow from
    ``z' = T(w_H) z_H`` (Sec. 3.1); :meth:`set_weights` maps ``z'`` through them to the
    new weights, so a swap between two samples carries the state over: swapping in equal
    weights changes nothing, and swapping in new weights moves x only by what the new model
    asks for, never by a state reset.

    On an operating range (ModelStructure) the operators work on ``u = x - x_c`` and the
    superposition on ``y_d - y_c``: ``x = x_c + H⁻¹[S⁻¹[y_d - y_c] - w_0 - K[u](k)]``.
    Commands, limits and :attr:`last_command` are in x [V].

    Parameters
    ----------
    weights : MPIWeights
        Valid weights (Kuhnen's constraints hold).
    state : OperatorState, optional
        Forward operator state before the first sample; relaxed at ``rest_input`` if omitted.
    rest_input : float, optional
        The drive the actuator rests at before the first command [V]: the first command is
        slew-limited from it. Default: the range's centre x_c, moved into ``x_limits``.
    x_limits : (float, float), optional
        Inclusive command range [V]. The command is clipped into it and the state follows
        the clipped command, which is what the actuator receives.
    max_step : float, optional
        Largest change of the command from one sample to the next [V] (a slew limit times
        T_s); limited the same way as the range.
    """

    def __init__(self, weights: MPIWeights, state: OperatorState | None = None,
                 x_limits: tuple[float, float] | None = None, max_step: float | None = None,
                 rest_input: float | None = None):
        self.structure = s = weights.structure
        self._x_c = s.input_centre
        self.x_limits = None
        if x_limits is not None:
            lo, hi = finite_scalar(x_limits[0], "x_min"), finite_scalar(x_limits[1], "x_max")
            if not lo < hi:
                raise ModelError(f"x limits need x_min < x_max, got {lo!r}, {hi!r}")
            self.x_limits = (lo, hi)
        self.max_step = None
        if max_step is not None:
            self.max_step = finite_scalar(max_step, "max_step")
            if self.max_step <= 0:
                raise ModelError(f"max_step must be > 0, got {self.max_step!r}")
        self.clipped = False  # whether the last command was clipped (range or slew)
        rest = self._x_c if rest_input is None else finite_scalar(rest_input, "rest input")
        if self.x_limits is not None:
            rest = min(max(rest, self.x_limits[0]), self.x_limits[1])
        initial = (state or OperatorState.relaxed(s, rest)).copy().check(s)
        # The command of the last sample; initially the input the actuator rests at.
        self.last_command = rest
        m = max(s.n_eigenvalues, 1)
        self._creep = initial.creep.reshape(-1).copy()                        # (n_K * m,)
        self._creep_r = np.repeat(s.creep_thresholds, s.n_eigenvalues)
        self._creep_g = np.tile(s.creep_gains, s.n_creep)
        self._creep_lower = -self._creep_r
        self._creep_u = np.empty_like(self._creep)          # scratch rows of the in-place update
        self._creep_clipped = np.empty_like(self._creep)
        self._creep_scale = 1.0 / m
        self._q = None
        self._install(weights, initial.play)

    # state ----------------------------------------------------------------------
    def _install(self, weights: MPIWeights, play_state: np.ndarray) -> None:
        weights.validate()
        w_inv, r_inv = weights.inverse_play()
        t_matrix = play_state_matrix(weights.play)
        # All per-weight constants are prepared here, so the swap is a few attribute writes.
        self._t_matrix = t_matrix
        self._t_inverse = None            # T⁻¹, made when first asked for (peek_state)
        self._w_inv, self._r_inv = w_inv, r_inv
        self._w_sup = np.array(weights.superposition)
        self._r_sup = np.ascontiguousarray(self.structure.superposition_thresholds, dtype=np.float64)
        self._play_r = np.ascontiguousarray(self.structure.play_thresholds, dtype=np.float64)
        self._w_offset = weights.offset
        self._chunk_constants = (float(self.structure.output_centre), self._r_sup, self._w_sup, float(self._w_offset))
        self._w_creep = np.repeat(np.asarray(weights.creep) * self._creep_scale, self.structure.n_eigenvalues)
        if play_state is not None:
            self._q = t_matrix @ play_state
        self.weights = weights

    @property
    def state(self) -> OperatorState:
        """The forward operator state (play outputs z_H = T⁻¹ z' and creep elements)."""
        s = self.structure
        return OperatorState(np.linalg.solve(self._t_matrix, self._q),
                             self._creep.reshape(s.n_creep, s.n_eigenvalues).copy())

    def peek_state(self) -> OperatorState:
        """The forward operator state for reading at once (the handover record, every chunk).

        z_H through a stored T⁻¹ (a matrix-vector product instead of a solve; equal to
        :attr:`state` to rounding), creep elements as a view of the live state, not a copy.
        """
        if self._t_inverse is None:
            self._t_inverse = np.linalg.inv(self._t_matrix)
        s = self.structure
        return OperatorState(self._t_inverse @ self._q, self._creep.reshape(s.n_creep, s.n_eigenvalues))

    def set_weights(self, weights: MPIWeights) -> None:
        """Swap in new weights before the next sample; raises :class:`ModelError` if they do not fit."""
        problem = weights.structure.mismatch(self.structure)
        if problem is not None:
            raise ModelError(f"weights belong to another model structure: {problem}")
        if np.array_equal(weights.play, self.weights.play):
            # z' depends on the play weights only: keep it as it is (no round trip through T).
            self._install(weights, None)
        else:
            self._install(weights, self.state.play)

    def resume(self, state: OperatorState, last_command: float) -> None:
        """Continue from a forward operator state another inverse left (a restart's handover).

        ``state`` is the forward state after the actuator received ``last_command``; it does
        not depend on the weights, so it fits whatever weights are installed now. The next
        command is slew-limited from ``last_command``: the amplifier has been holding it.
        """
        state = state.copy().check(self.structure)
        x = finite_scalar(last_command, "last command")
        if self.x_limits is not None and not self.x_limits[0] <= x <= self.x_limits[1]:
            raise ModelError(f"last command {x} V is outside the command range {self.x_limits}")
        self._q = self._t_matrix @ state.play
        self._creep[:] = state.creep.reshape(-1)
        self.last_command = x

    def hold_for(self, samples: int) -> None:
        """Advance the state through ``samples`` samples of the last command held (an actuator
        holding its input through missing commands).

        The play states do not move under a constant input that they have already seen. Each
        creep element outside its dead zone decays geometrically towards ``x -/+ r``:
        ``y_K(k+n) = T + (1 - g)^n (y_K(k) - T)`` with ``T = x - r sign(x - y_K(k))``, the
        closed form of ERRATA item 3's recursion for a constant input (0 <= g <= 1 keeps
        every element on its side of T), so a long hold costs one step.
        """
        n = int(samples)
        if n < 0:
            raise ModelError(f"cannot hold for {n} samples")
        if n == 0:
            return
        x = self.last_command - self._x_c
        self._q = self._follow(self.last_command, self._q)
        creep = self._creep
        offset = x - creep
        outside = np.abs(offset) > self._creep_r
        target = x - np.sign(offset) * self._creep_r
        decay = np.power(1.0 - self._creep_g, n)
        creep[outside] = (target + decay * (creep - target))[outside]

    # per sample -------------------------------------------------------------------
    def superposed(self, y_desired) -> np.ndarray:
        """S⁻¹[y_d - y_c] - w_0 for one value or a whole chunk (stateless, so it can be done ahead).

        Summed sample by sample in operator order (_kernels.superposed): the rounding does not
        depend on how many samples are evaluated together, so chunks of 10 (ROS) and of 1000
        (offline) give the same commands to the bit.
        """
        y = np.asarray(y_desired, dtype=np.float64)
        flat = np.ascontiguousarray(y.reshape(-1))
        z = _kernels.superposed(flat, np.ones(flat.shape[0], dtype=np.bool_), self.structure.output_centre,
                                self._r_sup, self._w_sup, self._w_offset)
        return float(z[0]) if y.ndim == 0 else z.reshape(y.shape)

    def command_chunk(self, y_desired: np.ndarray) -> tuple[np.ndarray, int, int]:
        """Commands for desired samples y_d, shape (n,) -> (n,); a non-finite y_d(k) holds the last
        command. :meth:`superposed` and the recursion of :meth:`step_superposed` (:meth:`hold` for
        non-finite samples) in one compiled call (_kernels.inverse_chunk; equal to the per-sample
        methods within 1e-12). Returns (x, samples clipped, samples held).
        """
        y = np.ascontiguousarray(y_desired, dtype=np.float64)
        lo, hi = self.x_limits if self.x_limits is not None else (-np.inf, np.inf)
        step = np.inf if self.max_step is None else self.max_step
        x, clipped, held, self.last_command = _kernels.inverse_chunk(
            y, *self._chunk_constants, self._q, self._creep, self._w_inv, self._r_inv, self._w_creep,
            self._t_matrix, self._play_r, self._creep_r, self._creep_g, self._x_c, lo, hi, step, self.last_command)
        return x, clipped, held

    def step_superposed(self, z: float) -> float:
        """Command for S⁻¹[y_d(k)] = z; advances the state."""
        v = z - float(self._w_creep @ self._creep)
        q_before = self._q
        q = clip_ufunc(q_before, v - self._r_inv, v + self._r_inv)   # max(v - r, min(v + r, q)), r >= 0
        x = float(self._w_inv @ q) + self._x_c
        if self.x_limits is not None or self.max_step is not None:
            clipped = self.limit(x)
            self.clipped = clipped != x
            if self.clipped:
                x = clipped
                q = self._follow(x, q_before)
        self._q = q
        self._advance_creep(x - self._x_c)
        self.last_command = x
        return x

    def _follow(self, x: float, q_before: np.ndarray) -> np.ndarray:
        """z' after applying the command ``x`` (not the one the inverse chose) from ``q_before``.

        The forward play states move with what the actuator received and are mapped back,
        so z' stays consistent with it (used for clipped and held commands).
        """
        play = np.linalg.solve(self._t_matrix, q_before)
        r = self.structure.play_thresholds
        u = x - self._x_c
        return self._t_matrix @ np.maximum(u - r, np.minimum(u + r, play))

    def _advance_creep(self, x: float) -> None:
        """Creep elements one sample on with input u = x - x_c (ERRATA item 3), in place."""
        creep_advance(x, self._creep, self._creep_lower, self._creep_r, self._creep_g, self._creep_u,
                      self._creep_clipped)

    def limit(self, x: float) -> float:
        """``x`` moved into the command range and within ``max_step`` of the last command."""
        if self.max_step is not None:
            x = min(max(x, self.last_command - self.max_step), self.last_command + self.max_step)
        if self.x_limits is not None:
            x = min(max(x, self.x_limits[0]), self.x_limits[1])
        return x

    def step(self, y_desired: float) -> float:
        """Command x(k) for the desired output y_d(k); advances the state."""
        return self.step_superposed(float(self.superposed(y_desired)))

    def hold(self) -> float:
        """Repeat the previous command for one sample (advancing the creep state), and return it."""
        x = self.last_command
        self._q = self._follow(x, self._q)
        self._advance_creep(x - self._x_c)
        return x

    def run(self, y_desired: np.ndarray) -> np.ndarray:
        """Commands for a whole desired signal, shape (N,) -> (N,)."""
        return self.command_chunk(finite_vector(y_desired, "y_d"))[0]


def invert(weights: MPIWeights, y_desired: np.ndarray, state: OperatorState | None = None) -> np.ndarray:
    """x = Γ⁻¹[y_d] for a whole signal from ``state`` (relaxed at the range's centre if omitted)."""
    return InverseModel(weights, state).run(y_desired)
