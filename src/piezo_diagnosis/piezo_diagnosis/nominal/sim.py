# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The user's simulation as the nominal model (:class:`SimNominal`)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from piezo_hysteresis.metrics import nrmse_centred

from ..signals import drive_changes
from ..statistics import difference_noise_floor, noise_floor
from .mpi import MPINominal
from .protocol import Nominal
from .stage import StageNominal


def calibration(y_sim: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Gain and offset taking ``y_sim`` to ``y`` (shape (n,) each): the geometric-mean
    (reduced major axis) line, gain = sign(cov) std(y) / std(y_sim).

    Not least squares: a least-squares gain shrinks by the correlation of the two signals, so
    a simulation that lags the recording by a phase phi would be calibrated down by cos(phi)
    (0.65 for 1.4 ms at 100 Hz) and every effect then tried on a nominal that is too small.
    A lag, a low-pass or noise leave the spread of the output alone.
    """
    ys, yr = y_sim - y_sim.mean(), y - y.mean()
    spread = float(np.std(ys))
    if not spread > 0:
        raise ValueError("the simulation is constant on the training part: it cannot be calibrated")
    gain = math.copysign(float(np.std(yr)) / spread, float(ys @ yr) or 1.0)
    return gain, float(y.mean() - gain * y_sim.mean())


def robust_error(x: np.ndarray, y: np.ndarray, prediction: np.ndarray) -> float:
    """The typical size of ``y - prediction`` (1.4826 x its MAD) where the drive ``x`` moves,
    over the spread of ``y``.

    How the surrogate of a simulation that is a measurement is chosen: a recording's switch-on
    step rings in a way a free-weight MPI cannot follow, and over that one second its rms dwarfs
    the rest (the shared recording: 1.1 um there, 0.057 elsewhere, the noise); by rms the stage
    model won, 0.45 um off everywhere else, and a saturation acting on it came out with a drift
    beside it. Where the drive moves: a hold of most of the recording would make the median a
    measure of the hold alone. (For a simulator's output, rms stays the test: chosen so, four
    cases of the other-simulator study changed surrogate and two of them gained a second effect.)
    """
    moving = drive_changes(x) + 1
    rows = moving if moving.size >= 16 else np.arange(y.shape[0])
    r = y[rows] - prediction[rows]
    return float(1.4826 * np.median(np.abs(r - np.median(r))) / max(float(np.std(y)), 1e-300))


def calibrated_noise_floor(gain: float, y_sim: np.ndarray, surrogate: Nominal) -> float:
    """The simulation's own noise floor, calibrated: |gain| x the smallest of that of ``y_sim``
    about its surrogate and those of its own third and fifth differences
    (``difference_noise_floor``: a surrogate's error is not the simulation's noise; the fifth
    differences of a 190 Hz multisine at 10 kHz are 4e-6 of it, the third 1e-3; white noise
    reads the same in all: 0.043, 0.043, 0.043 in the shared recording's longest hold).
    """
    return abs(gain) * min(noise_floor(y_sim - surrogate.prediction), difference_noise_floor(y_sim, 3),
                           difference_noise_floor(y_sim, 5))


@dataclass
class SimNominal:
    """The user's simulation, calibrated by a gain and an offset; a surrogate for drive effects.

    For effects on the drive side it carries a surrogate of the simulator (the better of a
    free-weight MPI and the project's stage model of the axis, identified from the drive and
    the simulated output; better by NRMSE, or by :func:`robust_error` for a simulation that is a
    measurement; its NRMSE reported), through which a modified drive is passed.
    """

    y_sim: np.ndarray
    gain: float
    offset: float
    surrogate: Nominal                       # MPINominal or StageNominal fitted to (x, y_sim)
    surrogate_error: float                   # NRMSE (about the mean) of the surrogate against y_sim
    prediction: np.ndarray
    #: The simulation's own noise floor over the calibrated residual's (sqrt of the sum of both
    #: noise variances when the simulation is a measurement, ~0 for a simulation).
    noise_share: float = 0.0
    #: Above this share the simulation is treated as a measurement (DiagnosisConfig.sim_noise_share).
    measured_above: float = 0.1
    #: The simulation's own noise floor, calibrated (|gain| x that of y_sim about its surrogate).
    own_noise_rms: float = 0.0
    name: str = "the simulation as given, calibrated (gain and offset on the training part)"
    reidentifiable: ClassVar[bool] = False   # the user's model, not one identified on the recording

    @classmethod
    def fit(cls, x: np.ndarray, y: np.ndarray, y_sim: np.ndarray, train: slice, sample_time: float,
            progress=None, axis: str = "x", measured_above: float = 0.1, **mpi_options) -> "SimNominal":
        gain, offset = calibration(y_sim[train], y[train])
        # The simulator is known on the whole drive: its surrogate may use all of it.
        whole = slice(0, x.shape[0])
        options = [MPINominal.fit(x, y_sim, whole, sample_time, progress=progress, **mpi_options)]
        try:
            options.append(StageNominal.fit(x, y_sim, whole, sample_time, axis))
        except (ValueError, RuntimeError):
            pass
        errors = [nrmse_centred(y_sim, o.prediction) for o in options]
        best = int(np.argmin(errors))
        prediction = gain * y_sim + offset
        own = calibrated_noise_floor(gain, y_sim, options[best])
        both = noise_floor(y[train] - prediction[train])
        if both > 0 and own / both > measured_above:
            # A second real run: the surrogate stands in for its noise-free output, where output
            # effects act (effect_output), and must be right where most of the samples are.
            best = int(np.argmin([robust_error(x, y_sim, o.prediction) for o in options]))
            own = calibrated_noise_floor(gain, y_sim, options[best])
        return cls(y_sim, float(gain), float(offset), options[best], errors[best], prediction,
                   noise_share=own / both if both > 0 else 0.0, measured_above=measured_above, own_noise_rms=own)

    def calibrated(self, gain: float, offset: float, y: np.ndarray, train: slice) -> "SimNominal":
        """The same simulation under another gain and offset (several recordings of one stage
        share the gain: ``shared_nominal.calibrate_together``); the noise share again.
        """
        prediction = gain * self.y_sim + offset
        own = calibrated_noise_floor(gain, self.y_sim, self.surrogate)
        both = noise_floor(y[train] - prediction[train])
        return dataclasses.replace(self, gain=float(gain), offset=float(offset), prediction=prediction,
                                   noise_share=own / both if both > 0 else 0.0, own_noise_rms=own,
                                   name="the simulation as given, calibrated (one gain for all recordings, an "
                                        "offset each, on their training parts)")

    @property
    def measured(self) -> bool:
        """The simulation carries measurement noise of its own (it is a second real run)."""
        return self.noise_share > self.measured_above

    @property
    def raw_output(self) -> np.ndarray:
        return self.y_sim

    @property
    def directions_kind(self) -> tuple:
        return (type(self).__name__, *self.surrogate.directions_kind)

    @property
    def effect_output(self) -> np.ndarray:
        if self.measured:
            return self.gain * self.surrogate.prediction + self.offset
        return self.prediction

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
                "calibration": {"gain": self.gain, "offset": self.offset},
                "simulation_noise_share": self.noise_share, "simulation_is_a_measurement": self.measured}

    def through(self, drive, y, train, sample_time, label, n_eigenvalues=None) -> "SimNominal":
        raise TypeError("the user's simulation is not identified on the recording: it cannot be identified again")

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """The offset and the directions of the simulator's surrogate weights (scaled by the
        gain): a simulation whose hysteresis parameters are a little off is re-calibrated, not
        reported as missing physics. The gain moves along the surrogate's own output (its
        weights scaled), not along ``y_sim``: a simulation that is a second real run has noise
        of its own, and a re-fit that could trade ``y_sim`` for its noise-free surrogate would
        favour the effects passed through the surrogate over those acting on ``y_sim`` (a
        delay) by removing that noise. A stage model's parameters scale it only roughly, so the
        surrogate's output is a direction itself.
        """
        j = self.surrogate.jacobian(rows)
        s = self.surrogate.prediction if rows is None else self.surrogate.prediction[rows]
        return np.column_stack([np.ones(j.shape[0]), s, self.gain * j])

    def gain_direction(self, n: int) -> tuple[np.ndarray, float]:
        """The surrogate's output and the calibrated gain: the effects scale with the gain."""
        return self.surrogate.prediction[:n], self.gain

    def calibration_directions(self) -> np.ndarray:
        """(N, 2) the offset and the gain, the latter along the surrogate's output (see :meth:`jacobian`)."""
        return np.column_stack([np.ones(self.surrogate.prediction.shape[0]), self.surrogate.prediction])

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        """The simulator's change for a modified drive, through its surrogate (scaled by the gain)."""
        return self.gain * self.surrogate.surrogate_difference(drive, n)

    def linear_drive_difference(self, transform, n: int | None = None) -> np.ndarray:
        """The simulation filtered itself, and the surrogate's share that does not commute:
        ``E[y] - y + g (S(E[x]) - E[S(x)])`` (``Nominal.linear_drive_difference``); y the output
        the output-side effects act on (the noise-free surrogate of a measured simulation, where
        this is the surrogate's difference alone).
        """
        n = self.x.shape[0] if n is None else n
        y, s = self.effect_output[:n], self.surrogate.prediction[:n]
        return (transform(y) - y) + self.gain * (self.surrogate.surrogate_difference(transform(self.x[:n]), n)
                                                 - (transform(s) - s))

    def delay_transform(self, samples: float):
        """The band-limited shift (``candidates.shifted``): an all-pass at every fraction."""
        from ..candidates import shifted
        return lambda u: shifted(u, samples)

    def delay_difference(self, samples: float, n: int | None = None) -> np.ndarray:
        """The calibrated simulation shifted by ``samples`` (:meth:`delay_transform`)."""
        y = self.prediction if n is None else self.prediction[:n]
        return self.delay_transform(samples)(y) - y

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        return self.gain * self.surrogate.rate_dependent_difference(rate_gain, n)
