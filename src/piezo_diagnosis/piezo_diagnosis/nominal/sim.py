# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The user's simulation as the nominal model (:class:`SimNominal`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from piezo_hysteresis.metrics import nrmse_centred

from .mpi import MPINominal
from .protocol import Nominal
from .stage import StageNominal


@dataclass
class SimNominal:
    """The user's simulation, calibrated by a gain and an offset; a surrogate for drive effects.

    For effects on the drive side it carries a surrogate of the simulator (the better of a
    free-weight MPI and the project's stage model of the axis, identified from the drive and
    the simulated output, its error reported), through which a modified drive is passed.
    """

    y_sim: np.ndarray
    gain: float
    offset: float
    surrogate: Nominal                       # MPINominal or StageNominal fitted to (x, y_sim)
    surrogate_error: float                   # NRMSE (about the mean) of the surrogate against y_sim
    prediction: np.ndarray
    name: str = "the simulation as given, calibrated (gain and offset on the training part)"
    reidentifiable: ClassVar[bool] = False   # the user's model, not one identified on the recording

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, y_sim: np.ndarray, train: slice, sample_time: float,
            progress=None, axis: str = "x", **mpi_options) -> "SimNominal":
        design = np.column_stack([y_sim[train], np.ones(train.stop - train.start)])
        gain, offset = np.linalg.lstsq(design, y[train], rcond=None)[0]
        # The simulator is known on the whole drive: its surrogate may use all of it.
        whole = slice(0, x.shape[0])
        options = [MPINominal.fit(x, y_sim, whole, sample_time, progress=progress, **mpi_options)]
        try:
            options.append(StageNominal.fit(x, y_sim, whole, sample_time, axis))
        except (ValueError, RuntimeError):
            pass
        errors = [nrmse_centred(y_sim, o.prediction) for o in options]
        best = int(np.argmin(errors))
        return cls(y_sim, float(gain), float(offset), options[best], errors[best], gain * y_sim + offset)

    @property
    def x(self) -> np.ndarray:
        return self.surrogate.x

    @property
    def output_centre(self) -> float:
        return self.gain * self.surrogate.output_centre + self.offset

    @property
    def creep_eigenvalue_count(self) -> None:
        return None

    def describe(self) -> dict:
        return {"surrogate_nrmse": self.surrogate_error, "surrogate": self.surrogate.name,
                "calibration": {"gain": self.gain, "offset": self.offset}}

    def through(self, drive, y, train, sample_time, label, n_eigenvalues=None) -> "SimNominal":
        raise TypeError("the user's simulation is not identified on the recording: it cannot be identified again")

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """Gain and offset, and the directions of the simulator's surrogate weights (scaled by
        the gain): a simulation whose hysteresis parameters are a little off is re-calibrated,
        not reported as missing physics.
        """
        ys = self.y_sim if rows is None else self.y_sim[rows]
        return np.column_stack([ys, np.ones(ys.shape[0]), self.gain * self.surrogate.jacobian(rows)])

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        """The simulator's change for a modified drive, through its surrogate (scaled by the gain)."""
        return self.gain * self.surrogate.surrogate_difference(drive, n)

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        return self.gain * self.surrogate.rate_dependent_difference(rate_gain, n)
