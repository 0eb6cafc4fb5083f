# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The project's stage model of one axis, re-calibrated on the recording (:class:`StageNominal`)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis.sim.stage import DEFAULT_AXES, noise_free_output

from .protocol import Identified
from .stage_model import StageModel, fit, nominal_free


def stage_base_parameters(axis: str, x: np.ndarray, sample_time: float):
    """The project's stage model of ``axis`` at the recording's sample time and drive range.

    The amplifier range stays the stage's unless the drive leaves it (a lab recording at
    +-150 V): then it becomes +-max|x| with the play density's decay scaled alike. The
    sensor noise and converter are switched off (a noise-free prediction).
    """
    if axis not in DEFAULT_AXES:
        raise ValueError(f"axis {axis!r}: the stage has axes {', '.join(DEFAULT_AXES)}")
    base = DEFAULT_AXES[axis]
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
class StageNominal(Identified):
    """The project's stage physics of one axis with its MPI + creep parameters re-calibrated
    on the training part (stroke, play weight and decay, asymmetry, stiffening, creep, offset).
    """

    model: StageModel
    params: object                            # the fitted AxisParameters
    free: list
    prediction: np.ndarray
    axis: str = "x"
    name: str = "the project's stage model re-calibrated on the recording"

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, train: slice, sample_time: float, axis: str = "x") -> "StageNominal":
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
        return cls(model, fitted.params_, free, fitted.prediction_, axis)

    @property
    def x(self) -> np.ndarray:
        return self.model.x

    @property
    def effect_output(self) -> np.ndarray:
        return self.prediction

    @property
    def output_centre(self) -> float:
        return float(self.params.sensor_offset)

    @property
    def creep_eigenvalue_count(self) -> None:
        return None                           # the stage's own creep structure: no choice to keep

    def describe(self) -> dict:
        return {}

    def through(self, drive: np.ndarray, y: np.ndarray, train: slice, sample_time: float,
                label: str, n_eigenvalues: int | None = None) -> "StageNominal":
        """The stage model re-calibrated on ``drive`` and ``y`` (see MPINominal.through)."""
        fitted = StageNominal.fit(drive, y, train, sample_time, self.axis)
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
        n = self.x.shape[0] if n is None else n
        return noise_free_output(self.params, drive[:n], fast=True) - self.prediction[:n]

    def linear_drive_difference(self, transform, n: int | None = None) -> np.ndarray:
        """The filtered drive through this model (it is its own surrogate)."""
        x = self.x if n is None else self.x[:n]
        return self.surrogate_difference(transform(x), n)

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        n = self.x.shape[0] if n is None else n
        return noise_free_output(dataclasses.replace(self.params, rate_gain_s_per_v=rate_gain),
                                 self.x[:n], fast=True) - self.prediction[:n]
