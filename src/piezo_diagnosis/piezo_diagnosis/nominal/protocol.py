# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What a nominal model must offer the diagnosis (:class:`Nominal`)."""
from __future__ import annotations

from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from piezo_hysteresis.physics.processors import TimeDelay


@runtime_checkable
class Nominal(Protocol):
    """A model of the stage that predicts the recording before any missing physics.

    Candidate effects are judged by what they explain beyond the nominal's own parameters
    (``jacobian``: the directions those could still move in), and drive-side effects pass a
    modified drive through it (``surrogate_difference``).
    """

    name: str
    prediction: np.ndarray                    # (N,) output for the recorded drive
    #: Identified on the recording itself, so it can be identified again beside a candidate
    #: (backfitting, ``through``); a user's simulation is not.
    reidentifiable: ClassVar[bool]
    #: The calibration y = gain y_raw + offset of a simulation (1 and 0 for a model identified
    #: on the recording, whose gain is among its own parameters).
    gain: float
    offset: float
    #: The simulation's own noise floor, calibrated (0 for a noise-free model).
    own_noise_rms: float

    @property
    def measured(self) -> bool:
        """The prediction carries measurement noise of its own (a second real run as the
        simulation): shifts and clips are then fitted beside its calibration alone
        (``RecordingState.fits_apart``) and the noise they relocate is accounted for.
        """

    @property
    def raw_output(self) -> np.ndarray | None:
        """(N,) the simulation's output before calibration (several recordings of one stage
        share its gain: ``shared_nominal.calibrate_together``); None for an identified model.
        """

    @property
    def directions_kind(self) -> tuple:
        """What the Jacobian's columns mean: nominals of one kind may share their non-constant
        directions across recordings (``shared_nominal.SharedDirections``).
        """

    @property
    def x(self) -> np.ndarray:
        """(N,) the drive the prediction is for [V]."""

    @property
    def effect_output(self) -> np.ndarray:
        """(N,) the output the output-side effects act on: the prediction itself where it is
        noise-free; a simulation that is a measurement (a second real run) gives its
        noise-free surrogate instead, so that no effect gains by smoothing that noise.
        """

    @property
    def output_centre(self) -> float:
        """The output at the centre of the drive range from rest (the sensor offset)."""

    @property
    def creep_eigenvalue_count(self) -> int | None:
        """Its number of creep eigenvalues, or None if it has no such choice."""

    def jacobian(self, rows: slice | None = None) -> np.ndarray:
        """d prediction / d own parameters, shape (N, p) (or the rows given), an offset column included."""

    def calibration_directions(self) -> np.ndarray:
        """(N, 2) the offset and the gain direction of the calibration alone."""

    def calibrated(self, gain: float, offset: float, y: np.ndarray, train: slice) -> "Nominal":
        """The same simulation under another gain and offset (only if ``raw_output`` is not None)."""

    def gain_direction(self, n: int) -> tuple[np.ndarray, float] | None:
        """``(v, g)`` over the first n samples if the prediction is a simulation scaled by a
        calibrated gain g along v, whose effects scale with it (``profile.Profile``); else None.
        """

    def surrogate_difference(self, drive: np.ndarray, n: int | None = None) -> np.ndarray:
        """(n,) change of the prediction over the first n samples when the drive is ``drive``."""

    def linear_drive_difference(self, transform, n: int | None = None) -> np.ndarray:
        """(n,) change of the prediction over the first n samples when the drive passes through
        ``transform``, a linear time-invariant filter with unity DC gain from rest (a low-pass:
        ``transform(signal) -> signal``, shape (n,) -> (n,)).

        A model identified on the recording takes the filtered drive. The user's simulation is
        filtered itself, as a delay shifts it (exact for a linear stage), and the surrogate
        adds only what hysteresis does not commute with: ``E[y_sim] - y_sim + g (S(E[x]) -
        E[S(x)])``, S the surrogate, so its own error enters to second order only.
        """

    def delay_transform(self, samples: float):
        """How this nominal delays a signal by ``samples`` (fractional): ``signal -> signal``,
        (n,) -> (n,), the delay :meth:`delay_difference` makes; a delay composed with other
        drive effects acts on the prediction they changed with it (``judge.effects_signature``).
        """

    def delay_difference(self, samples: float, n: int | None = None) -> np.ndarray:
        """(n,) change of the prediction over the first n samples when the stage acts ``samples``
        (fractional) later. A model identified on the recording takes the delayed drive; the
        user's simulation is itself delayed, which a time-invariant stage allows, whatever its
        surrogate's error.
        """

    def rate_dependent_difference(self, rate_gain: float, n: int | None = None) -> np.ndarray:
        """(n,) change when the play thresholds widen with the drive rate, r_i (1 + c |dx/dt|)."""

    def through(self, drive: np.ndarray, y: np.ndarray, train: slice, sample_time: float, label: str,
                n_eigenvalues: int | None = None) -> "Nominal":
        """The same kind of model identified again on ``drive`` and ``y`` (only if ``reidentifiable``)."""

    def describe(self) -> dict:
        """Further report.json fields of the nominal (``{}`` if none)."""


class Identified:
    """What a model identified on the recording answers to the questions a simulation's
    calibration raises (mixed into :class:`~.mpi.MPINominal` and :class:`~.stage.StageNominal`).
    """

    reidentifiable: ClassVar[bool] = True
    gain: ClassVar[float] = 1.0
    offset: ClassVar[float] = 0.0
    own_noise_rms: ClassVar[float] = 0.0
    measured: ClassVar[bool] = False
    raw_output: ClassVar[None] = None

    @property
    def directions_kind(self) -> tuple:
        return (type(self).__name__,)

    def calibration_directions(self) -> np.ndarray:
        """The offset and the model's own output."""
        return np.column_stack([np.ones(self.prediction.shape[0]), self.prediction])

    def calibrated(self, gain, offset, y, train):
        raise TypeError(f"{self.name}: identified on the recording, not a simulation to calibrate")

    def gain_direction(self, n: int) -> None:
        """None: the model is identified on the recording, its gain among its own parameters."""
        return None

    def delay_transform(self, samples: float):
        """The stage's own delay of the drive (``effects.TimeDelay``), at rest before it."""
        return lambda u: TimeDelay(samples, 1.0, initial=float(u[0]))(u)

    def delay_difference(self, samples: float, n: int | None = None) -> np.ndarray:
        """The drive delayed as the stage's physics delays it (:meth:`delay_transform`)."""
        x = self.x if n is None else self.x[:n]
        return self.surrogate_difference(self.delay_transform(samples)(x), n)
