# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Operator states that depend only on the input history, never on the weights."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.model.structure import ModelStructure


@dataclass
class OperatorState:
    """Play outputs and creep-element outputs driven by the input x.

    Both the forward model Γ and the inverse Γ⁻¹ keep *this* state: play states
    ``z_H`` (the paper's y_H0) and creep states ``Y_K`` are functions of the x history and
    the thresholds alone. Inverse-play states are derived from ``z_H`` through the current
    weights (Sec. 3.1), so a weight swap never resets anything. Like the operators, the
    values are referred to the input centre x_c of the structure (they are outputs of
    operators on u = x - x_c; for the paper's symmetric case x_c = 0).

    Attributes
    ----------
    play : ndarray, shape (n+1,)
        H_{r_Hi}[u](k-1), the play outputs after the last sample [V, referred to x_c].
    creep : ndarray, shape (n_K, m)
        Creep-element outputs for the next sample, y_K(k) [V, referred to x_c].
    """

    play: np.ndarray
    creep: np.ndarray

    @classmethod
    def relaxed(cls, structure: ModelStructure, x0: float | None = None) -> "OperatorState":
        """The state after a long rest at the drive ``x0`` [V], coming from a stage
        demagnetised at the centre x_c of its range (``x0`` = x_c if omitted).

        Play outputs ``clip(0, u0 - r, u0 + r)`` with ``u0 = x0 - x_c``, creep elements
        settled at the same values (their input minus output is inside the dead zone). For a
        unipolar drive resting at 0 V below the range's centre, every operator sits at
        ``u0 + r``: as after a move down to rest.
        """
        u0 = 0.0 if x0 is None else float(x0) - structure.input_centre
        play = np.clip(0.0, u0 - structure.play_thresholds, u0 + structure.play_thresholds)
        creep_row = np.clip(0.0, u0 - structure.creep_thresholds, u0 + structure.creep_thresholds)
        creep = np.repeat(creep_row[:, None], structure.n_eigenvalues, axis=1)
        return cls(play=play, creep=creep)

    def copy(self) -> "OperatorState":
        return OperatorState(self.play.copy(), self.creep.copy())

    def check(self, structure: ModelStructure) -> "OperatorState":
        if self.play.shape != (structure.n_play,) or self.creep.shape != (structure.n_creep, structure.n_eigenvalues):
            raise ModelError(f"operator state shapes {self.play.shape}, {self.creep.shape} do not fit the structure "
                             f"({structure.n_play},), ({structure.n_creep}, {structure.n_eigenvalues})")
        if not (np.all(np.isfinite(self.play)) and np.all(np.isfinite(self.creep))):
            raise ModelError("operator state is not finite")
        return self
