# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated stage as a model with free parameters, fitted to a recording by least squares.

The model *is* the stage physics of :mod:`piezo_hysteresis.sim.stage` (the code the
``piezo_sim`` node runs): some :class:`~piezo_hysteresis.sim.stage.AxisParameters` fields are
set free and fitted on the free-run simulation of the training part. Plain parameter
mismatch (a stroke or a hysteresis weight a few per cent off) is then re-calibrated, not
reported as missing physics.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from piezo_hysteresis.sim.stage import (
    AxisParameters,
    applied_drive,
    noise_free_output,
    operator_outputs,
    plant_weights,
)

@dataclass(frozen=True)
class Free:
    """A free parameter: an AxisParameters field, its bounds, and the typical size of a change
    (``scale``: the fit searches value / scale, which makes the finite-difference steps sensible).
    """

    field: str
    lower: float
    upper: float
    scale: float

    def to_z(self, value: float) -> float:
        return value / self.scale

    def from_z(self, z: float) -> float:
        return z * self.scale

    def bounds_z(self) -> tuple[float, float]:
        return self.to_z(self.lower), self.to_z(self.upper)


def nominal_free(base: AxisParameters, y_span: float) -> list[Free]:
    """The nominal MPI + creep parameters re-calibrated on every recording."""
    return [
        Free("stroke_um", 0.2 * base.stroke_um, 5.0 * base.stroke_um, 0.01 * base.stroke_um),
        Free("hysteresis_weight", 0.0, 1.0, 0.005),
        Free("hysteresis_decay_v", 0.02 * base.hysteresis_decay_v, 50 * base.hysteresis_decay_v,
             0.02 * base.hysteresis_decay_v),
        Free("asymmetry", -0.95, 0.95, 0.01),
        Free("stiffening", -0.2, 0.5, 0.002),
        Free("creep_weight", 0.0, 2.0, 0.005),
        Free("sensor_offset", -10 * y_span, 10 * y_span, 1e-3 * y_span),
    ]


class StageModel:
    """Noise-free sensor output of the stage physics for one recorded drive x.

    Only the MPI and creep parameters are fitted (:func:`nominal_free`), so the play and creep
    operator outputs (the expensive part) are those of the base parameters, computed once.
    """

    def __init__(self, base: AxisParameters, x: np.ndarray):
        self.base = base
        self.x = np.asarray(x, dtype=np.float64)
        self._operators = operator_outputs(base, plant_weights(base), applied_drive(base, self.x))

    def params(self, values: dict) -> AxisParameters:
        return dataclasses.replace(self.base, **values)

    def output(self, p: AxisParameters, n: int | None = None, fast: bool = False) -> np.ndarray:
        """Sensor output for x[:n] (all of x if n is None), shape (n,).

        ``fast`` evaluates the hysteresis map with BLAS and interpolation (equal to rounding);
        fits use it, final predictions do not.
        """
        n = self.x.shape[0] if n is None else n
        plays, creeps = self._operators
        return noise_free_output(p, self.x[:n], operators=(plays[:n], creeps[:n]), fast=fast)


@dataclass
class FitResult:
    """A least-squares fit of some free fields (attributes end in ``_`` as in scikit-learn)."""

    params_: AxisParameters
    values_: dict
    prediction_: np.ndarray      # whole recording, exact hysteresis map


def fit(model: StageModel, y: np.ndarray, train: slice, free: list[Free], start: dict,
        max_nfev: int = 60) -> FitResult:
    """Least squares on the free-run simulation over ``train`` (scipy's trust-region reflective).

    Parameters
    ----------
    model : StageModel
    y : ndarray, shape (N,)
        Recorded output.
    train : slice
        Samples the fit sees; the simulation runs from sample 0 (start-up state included).
    free : list of Free
    start : dict
        Start values of the free fields (clipped into their bounds).
    """
    lo, hi = np.array([f.bounds_z() for f in free]).T
    z0 = np.array([f.to_z(min(max(start[f.field], f.lower), f.upper)) for f in free])
    z0 = np.clip(z0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))

    def values(z):
        return {f.field: f.from_z(zi) for f, zi in zip(free, z)}

    def residual(z):
        try:
            return model.output(model.params(values(z)), train.stop, fast=True)[train] - y[train]
        except (ValueError, FloatingPointError):
            return np.full(train.stop - (train.start or 0), 1e6)

    sol = least_squares(residual, z0, bounds=(lo, hi), method="trf", x_scale=1.0, diff_step=1e-3,
                        max_nfev=max_nfev)
    vals = values(sol.x)
    p = model.params(vals)
    return FitResult(p, vals, model.output(p))
