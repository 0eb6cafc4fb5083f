# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Nominal models the diagnosis explains a recording with, before any missing physics.

Each nominal model predicts the real output from the drive and knows the directions in
which its own parameters could still move (``jacobian``): a candidate effect is judged by
what it explains *beyond* re-fitting those (a linearised profile fit), so that ordinary
parameter mismatch is never reported as missing physics.

- :class:`MPINominal`: the free-weight MPI identified on the real training part (the
  paper's QP, refined on the output error; ``piezo_hysteresis.identification.recording_fit``), with every weight free.
- :class:`SimNominal`: the user's simulation of the same drive, with a gain and an offset
  calibrated on the training part; for effects on the drive side it carries a surrogate of
  the simulator (a free-weight MPI identified from the drive and the simulated output, its
  error reported), through which a modified drive is passed.
- :func:`plain_play_baseline`: the unconstrained play-operator fit every verdict must beat.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis import OperatorState
from piezo_hysteresis.identification.refine import _weights_from, operator_outputs
from piezo_hysteresis.metrics import nrmse_centred
from piezo_hysteresis.model.forward import output_from_operators
from piezo_hysteresis.model.weights import superposition_partial_sums

from piezo_hysteresis.identification.recording_fit import drive_start, fit_mpi, fit_plain_play

#: The shortest creep time constant of a diagnosis nominal [s]. Creep elements of a few
#: samples act like an input lag, and would absorb the delays, low-passes and rate effects
#: the diagnosis is to find (the paper's structure starts at T_s).
MIN_CREEP_TIME_CONSTANT = 0.02


def creep_first_decade(sample_time: float) -> int:
    """Decades of T_s to skip so the shortest creep time constant is >= MIN_CREEP_TIME_CONSTANT."""
    return max(0, int(np.ceil(np.log10(MIN_CREEP_TIME_CONSTANT / sample_time) - 1e-9)))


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
    coupled: np.ndarray | None = None         # another axis' recorded output (cross-coupling), or None
    _theta0: np.ndarray = field(default=None, repr=False)
    options: dict = field(default_factory=dict, repr=False)   # the structure options it was identified with

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, train: slice, sample_time: float, progress=None,
            **structure_options) -> "MPINominal":
        # An idle lead-in before the drive starts only advances the operator state (experiment recording's rule).
        lead = max(int(train.start or 0), min(drive_start(x), train.stop - 1000))
        structure_options.setdefault("creep_first_decade", creep_first_decade(sample_time))
        f = fit_mpi(x, y, lead, train.stop, sample_time=sample_time, progress=progress, **structure_options)
        s = f.weights.structure
        return cls(f.weights, OperatorState.relaxed(s, float(x[0])), x, f.prediction,
                   notes=f.notes, _theta0=_theta(f.weights),
                   options={**structure_options, "n_eigenvalues": s.n_eigenvalues})

    def through(self, drive: np.ndarray, y: np.ndarray, train: slice, sample_time: float,
                label: str, n_eigenvalues: int | None = None) -> "MPINominal":
        """The same operators identified again (the creep eigenvalues selected again) on
        ``drive`` and ``y``: E_theta[x] for a drive-side effect folded into the nominal
        (``label`` names it), or the output with other effects' signatures taken off;
        ``n_eigenvalues`` fixes their number instead.
        """
        lead = max(int(train.start or 0), min(drive_start(self.x), train.stop - 1000))
        options = {**self.options, "n_eigenvalues": n_eigenvalues}     # None: selected again
        f = fit_mpi(drive, y, lead, train.stop, sample_time=sample_time, **options)
        return dataclasses.replace(self, weights=f.weights, start_state=OperatorState.relaxed(
            f.weights.structure, float(drive[0])), x=drive, prediction=f.prediction, notes=f.notes,
            _theta0=_theta(f.weights), name=self.name + (f", its drive through {label}" if label else ""))

    # ---------------------------------------------------------------- predictions
    def operators(self, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return operator_outputs(self.weights.structure, drive, self.start_state)

    def predict(self, drive: np.ndarray | None = None, weights=None, fast: bool = False) -> np.ndarray:
        """Output for ``drive`` (the recorded one if None) with ``weights`` (the nominal ones);
        ``fast``: BLAS and interpolation, equal to rounding (for the candidates' fits).
        """
        plays, creeps = self.operators(self.x if drive is None else drive)
        return output_from_operators(weights or self.weights, plays, creeps, fast=fast)

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """d prediction / d weights by central differences on the refinement's parameters;
        shape (N, p). The directions a candidate's fit may also move the nominal along.
        """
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

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        """Change of the prediction over the first n samples when the drive is ``drive``
        (those n samples) instead of the recorded one; shape (n,).
        """
        n = self.x.shape[0] if n is None else n
        return self.predict(drive[:n], fast=True) - self.prediction[:n]

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        """Change of the prediction over the first n samples when the play thresholds widen
        with the drive rate, r_i (1 + c |dx/dt|) (effects.RateDependentPlay).
        """
        from piezo_hysteresis.sim.effects import RateDependentPlay
        n = self.x.shape[0] if n is None else n
        s = self.weights.structure
        u = self.x[:n] - s.input_centre
        plays = RateDependentPlay(s.play_thresholds, rate_gain, s.sample_time, self.start_state.play,
                                  float(u[0]))(u)
        _, creeps = self.operators(self.x[:n])
        return output_from_operators(self.weights, plays, creeps, fast=True) - self.prediction[:n]


@dataclass
class SimNominal:
    """The user's simulation, calibrated by a gain and an offset; a surrogate for drive effects."""

    y_sim: np.ndarray
    gain: float
    offset: float
    surrogate: object                        # MPINominal or StageNominal fitted to (x, y_sim)
    surrogate_error: float                   # NRMSE (about the mean) of the surrogate against y_sim
    prediction: np.ndarray
    name: str = "the simulation as given, calibrated (gain and offset on the training part)"
    coupled: np.ndarray | None = None

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, y_sim: np.ndarray, train: slice, sample_time: float,
            progress=None) -> "SimNominal":
        design = np.column_stack([y_sim[train], np.ones(train.stop - train.start)])
        gain, offset = np.linalg.lstsq(design, y[train], rcond=None)[0]
        # The simulator is known on the whole drive: its surrogate may use all of it. The
        # better of a free-weight MPI and the project's stage model (re-calibrated) carries the
        # drive-side effects; its error against the simulation is reported.
        whole = slice(0, x.shape[0])
        options = [MPINominal.fit(x, y_sim, whole, sample_time, progress=progress)]
        try:
            options.append(StageNominal.fit(x, y_sim, whole, sample_time))
        except (ValueError, RuntimeError):
            pass
        errors = [nrmse_centred(y_sim, o.prediction) for o in options]
        best = int(np.argmin(errors))
        return cls(y_sim, float(gain), float(offset), options[best], errors[best], gain * y_sim + offset)

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """Gain and offset, and the directions of the simulator's surrogate weights (scaled by
        the gain): a simulation whose hysteresis parameters are a little off is re-calibrated,
        not reported as missing physics.
        """
        ys = self.y_sim if rows is None else self.y_sim[rows]
        return np.column_stack([ys, np.ones(ys.shape[0]), self.gain * self.surrogate.jacobian(rows)])

    @property
    def x(self) -> np.ndarray:
        return self.surrogate.x

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        """The simulator's change for a modified drive, through its surrogate (scaled by the gain)."""
        return self.gain * self.surrogate.surrogate_difference(drive, n)

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        return self.gain * self.surrogate.rate_dependent_difference(rate_gain, n)


def plain_play_baseline(x: np.ndarray, y: np.ndarray, train: slice) -> np.ndarray:
    """The unconstrained 11-weight play-operator least-squares fit, prediction of the whole recording."""
    lead = max(int(train.start or 0), min(drive_start(x), train.stop - 1000))
    return fit_plain_play(x, y, lead, train.stop).prediction


def stage_base_parameters(axis: str, x: np.ndarray, sample_time: float):
    """The project's stage model of that axis at the recording's sample time and drive range.

    The amplifier range stays the stage's unless the drive leaves it (a lab recording at
    +-150 V): then it becomes +-max|x| with the play density's decay scaled alike. The
    sensor noise and converter are switched off (a noise-free prediction).
    """
    from piezo_hysteresis.sim.stage import DEFAULT_AXES
    base = DEFAULT_AXES.get(axis, DEFAULT_AXES["x"])
    x_max = float(np.max(np.abs(x)))
    lo, hi = base.input_min_v, base.input_max_v
    decay = base.hysteresis_decay_v
    if x_max > max(abs(lo), abs(hi)):
        decay *= x_max / max(abs(lo), abs(hi))
        lo, hi = -x_max, x_max
    return dataclasses.replace(base, sample_time_s=sample_time, input_min_v=lo, input_max_v=hi,
                               rest_input_v=float(np.clip(x[0], lo, hi)), hysteresis_decay_v=decay,
                               sensor_noise=0.0, adc_bits=32)


@dataclass
class StageNominal:
    """The project's stage physics with its MPI + creep parameters re-calibrated on the
    training part (stroke, play weight and decay, asymmetry, stiffening, creep, offset).
    """

    model: object                             # model.StageModel
    params: object                            # the fitted AxisParameters
    free: list
    prediction: np.ndarray
    name: str = "the project's stage model re-calibrated on the recording"
    coupled: np.ndarray | None = None

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, train: slice, sample_time: float, axis: str = "x") -> "StageNominal":
        from .model import StageModel, fit, nominal_free
        base = stage_base_parameters(axis, x, sample_time)
        model = StageModel(base, x)
        n_train = train.stop
        y_def = model.output(base, n_train)
        k, c = np.linalg.lstsq(np.column_stack([y_def[train], np.ones(n_train - (train.start or 0))]), y[train],
                               rcond=None)[0]
        free = nominal_free(base, float(np.ptp(y)))
        start = {f.field: getattr(base, f.field) for f in free}
        start.update(stroke_um=base.stroke_um * (k if k > 0 else 1.0), sensor_offset=c)
        fitted = fit(model, y, train, free, start, max_nfev=100)
        return cls(model, fitted.params_, free, fitted.prediction_)

    @property
    def x(self) -> np.ndarray:
        return self.model.x

    def through(self, drive: np.ndarray, y: np.ndarray, train: slice, sample_time: float,
                label: str, n_eigenvalues: int | None = None) -> "StageNominal":
        """The stage model re-calibrated on ``drive`` and ``y`` (see MPINominal.through)."""
        fitted = StageNominal.fit(drive, y, train, sample_time)
        return dataclasses.replace(fitted, name=self.name + (f", its drive through {label}" if label else ""))

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        cols = []
        for f in self.free:
            v = getattr(self.params, f.field)
            h = 1e-4 * f.scale
            up = self.model.output(dataclasses.replace(self.params, **{f.field: v + h}), fast=False)
            cols.append((up - self.prediction) / h)
        cols.append(np.ones(self.prediction.shape[0]))
        jac = np.column_stack(cols)
        return jac if rows is None else jac[rows]

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        from piezo_hysteresis.sim.stage import noise_free_output
        n = self.x.shape[0] if n is None else n
        return noise_free_output(self.params, drive[:n], fast=True) - self.prediction[:n]

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        from piezo_hysteresis.sim.stage import noise_free_output
        n = self.x.shape[0] if n is None else n
        return noise_free_output(dataclasses.replace(self.params, rate_gain_s_per_v=rate_gain),
                                 self.x[:n], fast=True) - self.prediction[:n]

    @property
    def output_offset(self) -> float:
        return float(self.params.sensor_offset)
