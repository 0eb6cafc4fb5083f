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
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from piezo_hysteresis.model.operators import play_batch
from piezo_hysteresis.sim import effects
from piezo_hysteresis.sim.stage import (
    AxisParameters,
    applied_drive,
    input_chain,
    noise_free_output,
    operator_outputs,
    plant_weights,
)

#: Fields that change what reaches the play operators: the operator outputs are recomputed.
INPUT_FIELDS = ("delay_s", "slew_v_per_s", "amplifier_cutoff_hz", "rate_gain_s_per_v")


@dataclass(frozen=True)
class Free:
    """A free parameter: an AxisParameters field, its bounds and how it is searched.

    ``log`` searches log(value) (for quantities spanning decades); ``scale`` is the typical
    size of a change, which makes the finite-difference steps sensible.
    """

    field: str
    lower: float
    upper: float
    scale: float
    log: bool = False

    def to_z(self, value: float) -> float:
        return math.log(value) if self.log else value / self.scale

    def from_z(self, z: float) -> float:
        return math.exp(z) if self.log else z * self.scale

    def bounds_z(self) -> tuple[float, float]:
        return self.to_z(self.lower), self.to_z(self.upper)

    def dvalue_dz(self, value: float) -> float:
        return value if self.log else self.scale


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

    Operator outputs (the expensive part) are cached per value of the input-side fields;
    with ``approximate_creep`` the creep operators of the recorded drive are passed through
    the input-side effects instead of re-running the creep recursion on the modified drive
    (exact for a whole-sample delay, close for the rest), which makes a search over an
    input effect about three times as fast. Final numbers are always computed with
    ``approximate_creep=False``.
    """

    def __init__(self, base: AxisParameters, x: np.ndarray, coupled_um: np.ndarray | None = None):
        self.base = base
        self.x = np.asarray(x, dtype=np.float64)
        self.coupled_um = coupled_um
        self._cache: dict = {}
        weights = plant_weights(base)
        self._structure = weights.structure
        without_input_effects = dataclasses.replace(base, **{f: 0.0 for f in INPUT_FIELDS})
        self._raw_ops = operator_outputs(without_input_effects, weights,
                                         applied_drive(without_input_effects, self.x))

    def params(self, values: dict) -> AxisParameters:
        return dataclasses.replace(self.base, **values)

    def _operators(self, p: AxisParameters, n: int, approximate_creep: bool):
        key = tuple(getattr(p, f) for f in INPUT_FIELDS) + (approximate_creep,)
        if not any(key[:-1]):
            return self._raw_ops
        cached = self._cache.get(key)
        if cached is None or cached[0].shape[0] < n:
            if len(self._cache) > 8:
                self._cache.clear()
            # Causal operators: only the first n samples are needed (a fit sees the training part).
            x = self.x[:n]
            if approximate_creep:
                u = applied_drive(p, x)
                s = self._structure
                plays = (effects.RateDependentPlay(s.play_thresholds, p.rate_gain_s_per_v, p.sample_time_s)(u)
                         if p.rate_gain_s_per_v > 0 else play_batch(u, s.play_thresholds))
                # Creep commutes with a delay and nearly with a low-pass: pass the creep of the
                # recorded drive through the same input chain instead of re-running its recursion.
                creeps = self._raw_ops[1][:n].copy()
                for j in range(creeps.shape[1]):
                    for stage in input_chain(p):
                        creeps[:, j] = stage(creeps[:, j])
                cached = (plays, creeps)
            else:
                cached = operator_outputs(p, plant_weights(p), applied_drive(p, x))
            self._cache[key] = cached
        return cached

    def output(self, p: AxisParameters, n: int | None = None, approximate_creep: bool = False,
               fast: bool = False) -> np.ndarray:
        """Sensor output for x[:n] (all of x if n is None), shape (n,).

        ``fast`` evaluates the hysteresis map with BLAS and interpolation (equal to rounding);
        fits use it, final predictions do not.
        """
        n = self.x.shape[0] if n is None else n
        plays, creeps = self._operators(p, n, approximate_creep)
        coupled = None if self.coupled_um is None else self.coupled_um[:n]
        return noise_free_output(p, self.x[:n], operators=(plays[:n], creeps[:n]), coupled_um=coupled, fast=fast)


@dataclass
class FitResult:
    """A least-squares fit of some free fields (attributes end in ``_`` as in scikit-learn)."""

    params_: AxisParameters
    values_: dict
    std_: dict
    prediction_: np.ndarray      # whole recording, exact operators
    sse_train_: float
    n_train_: int
    n_free_: int
    success_: bool
    message_: str

    @property
    def bic_(self) -> float:
        """Gaussian BIC of the training fit: n log(SSE/n) + k log n."""
        n = self.n_train_
        return n * math.log(max(self.sse_train_, 1e-300) / n) + self.n_free_ * math.log(n)


def fit(model: StageModel, y: np.ndarray, train: slice, free: list[Free], start: dict,
        fixed: dict | None = None, max_nfev: int = 60, exact: bool = False) -> FitResult:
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
    fixed : dict, optional
        Further fields held at given values (accepted effects, for instance).
    exact : bool
        Compute the creep operators for every trial input (slower); otherwise input-side
        effects are searched with the creep of the unmodified drive.
    """
    fixed = dict(fixed or {})
    n_end = train.stop
    input_free = any(f.field in INPUT_FIELDS for f in free) and not exact
    lo, hi = np.array([f.bounds_z() for f in free]).T
    z0 = np.array([f.to_z(min(max(start[f.field], f.lower), f.upper)) for f in free])
    z0 = np.clip(z0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))

    def values(z):
        return {**fixed, **{f.field: f.from_z(zi) for f, zi in zip(free, z)}}

    def residual(z):
        try:
            p = model.params(values(z))
            return model.output(p, n_end, approximate_creep=input_free, fast=True)[train] - y[train]
        except (ValueError, FloatingPointError):
            return np.full(train.stop - train.start, 1e6)

    sol = least_squares(residual, z0, bounds=(lo, hi), method="trf", x_scale=1.0, diff_step=1e-3,
                        max_nfev=max_nfev)
    vals = values(sol.x)
    p = model.params(vals)
    prediction = model.output(p)
    r_train = prediction[train] - y[train]
    sse = float(r_train @ r_train)
    n = r_train.shape[0]
    std = {}
    try:
        jac = sol.jac
        cov_z = np.linalg.pinv(jac.T @ jac) * sse / max(n - len(free), 1)
        for i, f in enumerate(free):
            std[f.field] = float(math.sqrt(max(cov_z[i, i], 0.0)) * abs(f.dvalue_dz(vals[f.field])))
    except (np.linalg.LinAlgError, ValueError):
        std = {f.field: float("nan") for f in free}
    return FitResult(p, {f.field: vals[f.field] for f in free}, std, prediction, sse, n,
                     len(free), bool(sol.success), str(sol.message))
