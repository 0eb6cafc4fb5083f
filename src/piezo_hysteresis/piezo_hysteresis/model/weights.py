# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Weights of the identified MPI model and Kuhnen's invertibility conditions."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_scalar, finite_vector
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.transform import invert_play_parameters, invert_superposition_parameters

#: Default lower bound on every inverse-superposition partial sum, relative to the nominal
#: slope (input half-span over output half-span) of the structure.
DEFAULT_SLOPE_EPS = 1e-3
#: Tolerance on sign constraints, for solutions that sit on a bound up to solver accuracy.
SIGN_TOLERANCE = 1e-9


def superposition_partial_sums(weights: np.ndarray) -> np.ndarray:
    """Partial sums of w'_S from the centre outwards, shape (2l+1,).

    Entry ``l + i`` is ``sum_{j=0..i} w'_Sj`` for i >= 0 and ``sum_{j=i..0} w'_Sj`` for
    i < 0: the slopes of the inverse superposition on each segment.
    """
    w = np.asarray(weights, dtype=np.float64)
    c = w.shape[0] // 2
    right = np.cumsum(w[c:])
    left = np.cumsum(w[c::-1])[::-1]
    return np.concatenate([left[:-1], right])


@dataclass(frozen=True, eq=False)
class MPIWeights:
    """Weights of the modified Prandtl-Ishlinskii model in its identified form (ERRATA item 4).

    Parameters
    ----------
    structure : ModelStructure
    play : array_like, shape (n+1,)
        w_H, with w_H0 = 1 after identification.
    superposition : array_like, shape (2l+1,)
        w'_S of the inverse superposition on ``structure.superposition_thresholds``.
    creep : array_like, shape (n_K,)
        w_K.
    offset : float
        w_0 [V], the constant of the identified form ``S'[v] = H[u] + K[u] + w_0``; must be
        0 for a structure without an offset weight.

    Construction checks shapes and finiteness only; :meth:`violations` and
    :meth:`validate` check Kuhnen's constraints.
    """

    structure: ModelStructure
    play: np.ndarray
    superposition: np.ndarray
    creep: np.ndarray
    offset: float = 0.0
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        s = self.structure
        for name, n in (("play", s.n_play), ("superposition", s.n_superposition), ("creep", s.n_creep)):
            arr = finite_vector(getattr(self, name), f"{name} weights", length=n)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        offset = finite_scalar(self.offset, "offset weight")
        if offset != 0.0 and not s.offset:
            raise ModelError(f"offset weight {offset!r} given, but the model structure has none")
        object.__setattr__(self, "offset", offset)

    # constructors -------------------------------------------------------------
    @classmethod
    def nominal(cls, structure: ModelStructure, gain: float) -> "MPIWeights":
        """The linear model ``y - y_c = gain * (x - x_c)``: no hysteresis, no creep (used before
        the first solve; for the paper's symmetric structure ``y = gain * x``).
        """
        if not np.isfinite(gain) or gain <= 0:
            raise ModelError(f"nominal gain must be finite and > 0, got {gain!r}")
        play = np.zeros(structure.n_play)
        play[0] = 1.0
        sup = np.zeros(structure.n_superposition)
        sup[structure.superposition_centre] = 1.0 / gain   # x - x_c = (y - y_c) / gain
        return cls(structure, play, sup, np.zeros(structure.n_creep))

    @classmethod
    def from_vector(cls, structure: ModelStructure, w: np.ndarray) -> "MPIWeights":
        """From the QP variable ``w = (w~_H, w'_S, w_K[, w_0])`` of Eq. (8), with w_H0 = 1."""
        w = finite_vector(w, "weight vector", length=structure.n_parameters)
        n, s, k = structure.n_play - 1, structure.n_superposition, structure.n_creep
        offset = float(w[n + s + k]) if structure.offset else 0.0
        return cls(structure, np.concatenate([[1.0], w[:n]]), w[n:n + s], w[n + s:n + s + k], offset)

    # views --------------------------------------------------------------------
    @property
    def vector(self) -> np.ndarray:
        """The QP variable ``w = (w~_H, w'_S, w_K[, w_0])``, shape (n_parameters,)."""
        parts = [self.play[1:], self.superposition, self.creep]
        if self.structure.offset:
            parts.append([self.offset])
        return np.concatenate(parts)

    @property
    def output_offset(self) -> float:
        """The output at x = x_c from the relaxed state, y_c + S[w_0] [output unit]."""
        w_s, r_s = self.forward_superposition()
        from piezo_hysteresis.model.operators import superposition_operators
        return self.structure.output_centre + float((superposition_operators(self.offset, r_s) * w_s).sum())

    def violations(self, slope_eps: float = 0.0, tol: float = SIGN_TOLERANCE) -> list[str]:
        """Kuhnen's conditions that fail (empty when the model is valid and invertible).

        w_H0 > 0, w_Hi >= 0, w_K >= 0, and every inverse-superposition partial sum from the
        centre outwards > ``slope_eps`` times the structure's nominal slope (ERRATA
        "constraints"; relative, so the bound means the same in any output unit). These imply
        the inverse parameters satisfy w'_H0 > 0, w'_Hi <= 0.
        """
        out = []
        if self.play[0] <= 0:
            out.append(f"w_H0 = {self.play[0]:.6g} must be > 0")
        if self.play.size > 1 and self.play[1:].min() < -tol:
            i = int(np.argmin(self.play[1:])) + 1
            out.append(f"play weight w_H{i} = {self.play[i]:.6g} must be >= 0")
        if self.creep.size and self.creep.min() < -tol:
            i = int(np.argmin(self.creep))
            out.append(f"creep weight w_K{i} = {self.creep[i]:.6g} must be >= 0")
        sums = superposition_partial_sums(self.superposition)
        limit = max(slope_eps - tol, 0.0) * self.structure.nominal_slope
        bad = np.flatnonzero(sums <= limit)
        if bad.size:
            i = int(bad[0]) - self.structure.superposition_centre
            out.append(f"inverse-superposition partial sum at k={i} is {sums[bad[0]]:.6g}, must be > {limit:.3g}")
        return out

    def validate(self, slope_eps: float = 0.0) -> "MPIWeights":
        """Raise :class:`ModelError` unless the weights satisfy Kuhnen's conditions."""
        problems = self.violations(slope_eps)
        if problems:
            raise ModelError("weights violate the invertibility constraints: " + "; ".join(problems))
        return self

    def inverse_play(self) -> tuple[np.ndarray, np.ndarray]:
        """``(w'_H, r'_H)`` of the inverse play operator (Sec. 3.1), cached."""
        if "inverse_play" not in self._cache:
            self.validate()
            self._cache["inverse_play"] = invert_play_parameters(self.play,
                                                                 self.structure.play_thresholds)
        return self._cache["inverse_play"]

    def forward_superposition(self) -> tuple[np.ndarray, np.ndarray]:
        """``(w_S, r_S)`` of the forward superposition (Sec. 3.2 applied to w'_S, r'_S), cached."""
        if "forward_superposition" not in self._cache:
            self.validate()
            self._cache["forward_superposition"] = invert_superposition_parameters(
                self.superposition, self.structure.superposition_thresholds)
        return self._cache["forward_superposition"]

    def max_abs_difference(self, other: "MPIWeights") -> float:
        return float(np.max(np.abs(self.vector - other.vector)))
