"""Fit models to a recording: the MPI model through the core identifier, and a plain play-operator baseline."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from piezo_hysteresis import MPIWeights, RecursiveIdentifier, nrmse, paper_structure, simulate
from piezo_hysteresis.operators import play_batch
from piezo_hysteresis.thresholds import play_thresholds


@dataclass(frozen=True)
class RecordingFit:
    """A model of y from x on a recording: ``y_hat = offset + model(x)``."""

    prediction: np.ndarray
    offset: float
    weights: MPIWeights | None = None

    def nrmse(self, y: np.ndarray, part: slice) -> float:
        return nrmse(y[part], self.prediction[part])


def fit_mpi(x: np.ndarray, y: np.ndarray, lead_in: int, train_end: int, *, n_play: int = 11,
            n_superposition: int = 11, n_creep: int = 11, n_eigenvalues: int = 6, sample_time: float,
            output_unit: str = "") -> RecordingFit:
    """Identify the MPI model on ``[lead_in, train_end)`` and simulate the whole recording.

    ``x[:lead_in]`` (e.g. an idle start) only advances the operator state. The MPI model
    has no output offset; a sensor offset is fitted as one scalar by minimising the
    training output error (scipy's bounded scalar search, training samples only).
    """
    train = slice(lead_in, train_end)
    x_max = float(np.max(np.abs(x[train])))

    def identify(offset: float) -> RecordingFit:
        yc = y - offset
        structure = paper_structure(x_max, float(yc[train].min()), float(yc[train].max()), sample_time,
                                    n_play=n_play, n_superposition=n_superposition, n_creep=n_creep,
                                    n_eigenvalues=n_eigenvalues, output_unit=output_unit)
        ident = RecursiveIdentifier(structure, window_size=1)
        ident.warm_up(x[:lead_in])
        result = ident.add_database(x[train], yc[train])
        if not result.ok:
            raise RuntimeError(f"identification failed: {result.status}: {result.message}")
        y_hat, _ = simulate(result.weights, x)
        return RecordingFit(y_hat + offset, offset, result.weights)

    span = float(np.ptp(y[train]))
    centre = float(np.mean(y[train]))
    best = minimize_scalar(lambda o: nrmse(y[train], identify(o).prediction[train]),
                           bounds=(centre - 0.2 * span, centre + 0.2 * span), method="bounded",
                           options={"xatol": 1e-4 * span})
    return identify(float(best.x))


def fit_plain_play(x: np.ndarray, y: np.ndarray, lead_in: int, train_end: int, n_play: int = 11) -> RecordingFit:
    """Least-squares ``y = c + sum_i w_i H_{r_i}[x]`` on the training part (unconstrained baseline)."""
    train = slice(lead_in, train_end)
    r = play_thresholds(n_play - 1, float(np.max(np.abs(x[train]))))
    plays = play_batch(x, r)
    design = np.column_stack([plays, np.ones(x.shape[0])])
    coef, *_ = np.linalg.lstsq(design[train], y[train], rcond=None)
    return RecordingFit(design @ coef, float(coef[-1]))
