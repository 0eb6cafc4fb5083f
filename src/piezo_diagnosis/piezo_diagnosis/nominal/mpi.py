# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The free-weight MPI identified on the recording, as a nominal model (:class:`MPINominal`)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis import OperatorState
from piezo_hysteresis.identification.recording_fit import fit_mpi
from piezo_hysteresis.identification.refine import operator_outputs, refinement_parameters, weights_from_parameters
from piezo_hysteresis.model.forward import output_from_operators

from ..config import DiagnosisConfig
from ..signals import driven_from
from .protocol import Identified

_DEFAULTS = DiagnosisConfig()


def creep_first_decade(sample_time: float, min_time_constant: float = _DEFAULTS.min_creep_time_constant) -> int:
    """Decades of T_s to skip so that the shortest creep time constant is >= ``min_time_constant``."""
    return max(0, int(np.ceil(np.log10(min_time_constant / sample_time) - 1e-9)))


@dataclass
class MPINominal(Identified):
    """A free-weight MPI on the drive: prediction, Jacobian in its weights, modified drives.

    The weights are identified by the paper's QP and refined on the output error
    (:func:`piezo_hysteresis.identification.recording_fit.fit_mpi`), every weight free.
    """

    weights: object
    start_state: OperatorState
    drive: np.ndarray                         # (N,) [V]
    prediction: np.ndarray                    # (N,)
    name: str = "free-weight MPI identified on the recording"
    notes: str = ""
    theta: np.ndarray = field(default=None, repr=False)       # the refinement's parameters of ``weights``
    options: dict = field(default_factory=dict, repr=False)   # the structure options it was identified with
    lead_margin: int = _DEFAULTS.lead_margin                  # (signals.driven_from)

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, train: slice, sample_time: float, progress=None,
            min_creep_time_constant: float = _DEFAULTS.min_creep_time_constant,
            lead_margin: int = _DEFAULTS.lead_margin, **structure_options) -> "MPINominal":
        """Identified on ``train`` of the recording (an idle lead-in only advances the operator state)."""
        lead = driven_from(x, train, lead_margin)
        structure_options.setdefault("creep_first_decade", creep_first_decade(sample_time, min_creep_time_constant))
        f = fit_mpi(x, y, lead, train.stop, sample_time=sample_time, progress=progress, **structure_options)
        s = f.weights.structure
        return cls(f.weights, OperatorState.relaxed(s, float(x[0])), x, f.prediction, notes=f.notes,
                   theta=refinement_parameters(f.weights),
                   options={**structure_options, "n_eigenvalues": s.n_eigenvalues}, lead_margin=lead_margin)

    def through(self, drive: np.ndarray, y: np.ndarray, train: slice, sample_time: float,
                label: str, n_eigenvalues: int | None = None) -> "MPINominal":
        """The same operators identified again (the creep eigenvalues selected again) on
        ``drive`` and ``y``: E_theta[x] for a drive-side effect folded into the nominal
        (``label`` names it), or the output with other effects' signatures taken off;
        ``n_eigenvalues`` fixes their number instead.
        """
        options = {**self.options, "n_eigenvalues": n_eigenvalues}     # None: selected again
        lead = driven_from(self.drive, train, self.lead_margin)
        f = fit_mpi(drive, y, lead, train.stop, sample_time=sample_time, **options)
        return dataclasses.replace(self, weights=f.weights, start_state=OperatorState.relaxed(
            f.weights.structure, float(drive[0])), drive=drive, prediction=f.prediction, notes=f.notes,
            theta=refinement_parameters(f.weights), name=self.name + (f", its drive through {label}" if label else ""))

    @property
    def x(self) -> np.ndarray:
        return self.drive

    @property
    def effect_output(self) -> np.ndarray:
        return self.prediction

    @property
    def output_centre(self) -> float:
        return float(self.weights.output_offset)

    @property
    def creep_eigenvalue_count(self) -> int:
        return self.weights.structure.n_eigenvalues

    def describe(self) -> dict:
        return {}

    # ---------------------------------------------------------------- predictions
    def operators(self, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return operator_outputs(self.weights.structure, drive, self.start_state)

    def predict(self, drive: np.ndarray | None = None, weights=None, fast: bool = False) -> np.ndarray:
        """Output for ``drive`` (the recorded one if None) with ``weights`` (the nominal ones);
        ``fast``: BLAS and interpolation, equal to rounding (for the candidates' fits).
        """
        plays, creeps = self.operators(self.drive if drive is None else drive)
        return output_from_operators(weights or self.weights, plays, creeps, fast=fast)

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """d prediction / d weights by central differences on the refinement's parameters;
        shape (N, p). The directions a candidate's fit may also move the nominal along.
        """
        plays, creeps = self.operators(self.drive)
        if rows is not None:
            plays, creeps = plays[rows], creeps[rows]
        s = self.weights.structure
        theta = self.theta
        cols = []
        for i in range(theta.shape[0]):
            h = 1e-6 * max(1.0, abs(theta[i]))
            up, down = theta.copy(), theta.copy()
            up[i] += h
            down[i] -= h
            try:
                a = output_from_operators(weights_from_parameters(s, up), plays, creeps, fast=True)
                b = output_from_operators(weights_from_parameters(s, down), plays, creeps, fast=True)
                cols.append((a - b) / (2 * h))
            except ValueError:      # a bound at the nominal (a zero weight): one-sided
                a = output_from_operators(weights_from_parameters(s, up), plays, creeps, fast=True)
                cols.append((a - output_from_operators(self.weights, plays, creeps, fast=True)) / h)
        cols.append(np.ones(plays.shape[0]))        # an output offset (the sensor's)
        return np.column_stack(cols)

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        """Change of the prediction over the first n samples when the drive is ``drive``
        (those n samples) instead of the recorded one; shape (n,).
        """
        n = self.drive.shape[0] if n is None else n
        return self.predict(drive[:n], fast=True) - self.prediction[:n]

    def linear_drive_difference(self, transform, n: int | None = None) -> np.ndarray:
        """The filtered drive through this model (it is its own surrogate)."""
        x = self.x if n is None else self.x[:n]
        return self.surrogate_difference(transform(x), n)

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        """Change of the prediction over the first n samples when the play thresholds widen
        with the drive rate, r_i (1 + c |dx/dt|) (effects.RateDependentPlay).
        """
        from piezo_hysteresis.physics.processors import RateDependentPlay
        n = self.drive.shape[0] if n is None else n
        s = self.weights.structure
        u = self.drive[:n] - s.input_centre
        plays = RateDependentPlay(s.play_thresholds, rate_gain, s.sample_time, self.start_state.play,
                                  float(u[0]))(u)
        _, creeps = self.operators(self.drive[:n])
        return output_from_operators(self.weights, plays, creeps, fast=True) - self.prediction[:n]
