"""Nominal models the diagnosis explains a recording with, before any missing physics.

Each nominal model predicts the real output from the drive and knows the directions in
which its own parameters could still move (``jacobian``): a candidate effect is judged by
what it explains *beyond* re-fitting those (a linearised profile fit), so that ordinary
parameter mismatch is never reported as missing physics.

- :class:`MPINominal`: the free-weight MPI identified on the real training part (the
  paper's QP, refined on the output error; ``piezo_analysis.fit``), with every weight free.
- :class:`SimNominal`: the user's simulation of the same drive, with a gain and an offset
  calibrated on the training part; for effects on the drive side it carries a surrogate of
  the simulator (a free-weight MPI identified from the drive and the simulated output, its
  error reported), through which a modified drive is passed.
- :func:`plain_play_baseline`: the unconstrained play-operator fit every verdict must beat.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis import OperatorState
from piezo_hysteresis.metrics import nrmse_centred
from piezo_hysteresis.refine import _weights_from, operator_outputs
from piezo_hysteresis.forward import output_from_operators
from piezo_hysteresis.weights import superposition_partial_sums

from ..fit import fit_mpi, fit_plain_play


def _theta(weights) -> np.ndarray:
    """The refinement's parameters: (w~_H, partial sums of w'_S, w_K[, w_0])."""
    s = weights.structure
    return np.concatenate([weights.play[1:], superposition_partial_sums(weights.superposition), weights.creep,
                           [weights.offset] if s.offset else []])


@dataclass
class MPINominal:
    """A free-weight MPI on the drive: prediction, Jacobian in its weights, modified drives."""

    weights: object
    start_state: OperatorState
    x: np.ndarray
    prediction: np.ndarray                    # (N,)
    name: str = "free-weight MPI identified on the recording"
    notes: str = ""
    _theta0: np.ndarray = field(default=None, repr=False)

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, train: slice, sample_time: float, progress=None,
            **structure_options) -> "MPINominal":
        lead = int(train.start or 0)
        f = fit_mpi(x, y, lead, train.stop, sample_time=sample_time, progress=progress, **structure_options)
        s = f.weights.structure
        return cls(f.weights, OperatorState.relaxed(s, float(x[0])), x, f.prediction,
                   notes=f.notes, _theta0=_theta(f.weights))

    # ---------------------------------------------------------------- predictions
    def operators(self, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return operator_outputs(self.weights.structure, drive, self.start_state)

    def predict(self, drive: np.ndarray | None = None, weights=None) -> np.ndarray:
        """Output for ``drive`` (the recorded one if None) with ``weights`` (the nominal ones)."""
        plays, creeps = self.operators(self.x if drive is None else drive)
        return output_from_operators(weights or self.weights, plays, creeps)

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """d prediction / d weights by central differences on the refinement's parameters;
        shape (N, p). The directions a candidate's fit may also move the nominal along."""
        plays, creeps = self.operators(self.x)
        if rows is not None:
            plays, creeps = plays[rows], creeps[rows]
        s = self.weights.structure
        theta = self._theta0
        cols = []
        for i in range(theta.shape[0]):
            h = 1e-6 * max(1.0, abs(theta[i]))
            up, down = theta.copy(), theta.copy()
            up[i] += h
            down[i] -= h
            try:
                a = output_from_operators(_weights_from(s, up), plays, creeps, fast=True)
                b = output_from_operators(_weights_from(s, down), plays, creeps, fast=True)
                cols.append((a - b) / (2 * h))
            except ValueError:      # a bound at the nominal (a zero weight): one-sided
                a = output_from_operators(_weights_from(s, up), plays, creeps, fast=True)
                cols.append((a - output_from_operators(self.weights, plays, creeps, fast=True)) / h)
        cols.append(np.ones(plays.shape[0]))        # an output offset (the sensor's)
        return np.column_stack(cols)

    def surrogate_difference(self, drive: np.ndarray) -> np.ndarray:
        """Change of the prediction when the drive is ``drive`` instead of the recorded one."""
        return self.predict(drive) - self.prediction


@dataclass
class SimNominal:
    """The user's simulation, calibrated by a gain and an offset; a surrogate for drive effects."""

    y_sim: np.ndarray
    gain: float
    offset: float
    surrogate: MPINominal
    surrogate_error: float                   # NRMSE (about the mean) of the surrogate against y_sim
    prediction: np.ndarray
    name: str = "the simulation as given, calibrated (gain and offset on the training part)"

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, y_sim: np.ndarray, train: slice, sample_time: float,
            progress=None) -> "SimNominal":
        design = np.column_stack([y_sim[train], np.ones(train.stop - train.start)])
        gain, offset = np.linalg.lstsq(design, y[train], rcond=None)[0]
        # The simulator is deterministic and known on the whole drive: its surrogate may use all of it.
        surrogate = MPINominal.fit(x, y_sim, slice(0, x.shape[0]), sample_time, progress=progress)
        err = nrmse_centred(y_sim, surrogate.prediction)
        return cls(y_sim, float(gain), float(offset), surrogate, err, gain * y_sim + offset)

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        ys = self.y_sim if rows is None else self.y_sim[rows]
        return np.column_stack([ys, np.ones(ys.shape[0])])

    def surrogate_difference(self, drive: np.ndarray) -> np.ndarray:
        """The simulator's change for a modified drive, through its surrogate (scaled by the gain)."""
        return self.gain * self.surrogate.surrogate_difference(drive)


def plain_play_baseline(x: np.ndarray, y: np.ndarray, train: slice) -> np.ndarray:
    """The unconstrained 11-weight play-operator least-squares fit, prediction of the whole recording."""
    return fit_plain_play(x, y, int(train.start or 0), train.stop).prediction
