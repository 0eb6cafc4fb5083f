# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The working state of one recording under one nominal model (:class:`RecordingState`).

Everything a trial is judged with: the recording and its split, the noise floor, the drive's
phases, what the candidates need to know (:class:`~.candidates.Context`), the nominal and
its profile, and the current model (the nominal with the effects accepted so far). A value:
backfitting or accepting an effect makes a new one, nothing edits it.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis.metrics import nrmse_centred

from . import localise
from .candidates import Context
from .config import DiagnosisConfig
from .nominal.protocol import Nominal
from .profile import Profile
from .signals import Signals, driven_from


@dataclass(frozen=True)
class Split:
    """The first ``n_train`` samples are the training part every fit sees; the rest is held out."""

    n: int
    n_train: int

    @classmethod
    def of(cls, n: int, train_fraction: float) -> "Split":
        return cls(n, int(round(train_fraction * n)))

    @classmethod
    def on_excitation(cls, x: np.ndarray, train_fraction: float, min_travel: float = 0.5) -> "Split":
        """The training part holds ``train_fraction`` of the samples, and at least ``min_travel``
        of the drive's travel (its total variation sum |x[k+1] - x[k]|).

        A recording that opens with a long hold (or rests while it rings after the switch-on)
        has its split moved on until the training part has seen as much excitation as the
        held-out part, so that no fit is made on a hold alone and none extrapolates to a drive
        it has seen less of than it is judged on; one that ends with a dwell keeps its share of
        samples, so the dwell is in both parts.

        Parameters
        ----------
        x : ndarray, shape (N,)
            The drive; it must not be constant.
        """
        n = x.shape[0]
        travel = np.cumsum(np.abs(np.diff(x)))
        if not travel.size or not travel[-1] > 0:
            raise ValueError("the drive never moves: no excitation to split")
        by_travel = int(np.searchsorted(travel, min_travel * travel[-1])) + 1
        return cls(n, max(int(round(train_fraction * n)), min(by_travel, n - 1)))

    @property
    def train(self) -> slice:
        return slice(0, self.n_train)

    @property
    def holdout(self) -> slice:
        return slice(self.n_train, self.n)


@dataclass(frozen=True, eq=False)
class HeldOut:
    """The recorded output, its split and the noise floor: what a held-out comparison needs."""

    y: np.ndarray                             # (N,)
    split: Split
    noise_rms: float

    def nrmse(self, prediction: np.ndarray) -> float:
        """NRMSE about the mean of ``prediction`` (N,) on the held-out part."""
        ho = self.split.holdout
        return nrmse_centred(self.y[ho], prediction[ho])


@dataclass(frozen=True, eq=False)
class RecordingState:
    """One recording, its nominal and the current model.

    Attributes
    ----------
    signals : Signals
    split : Split
    noise_rms : float
        The sensor noise floor [output unit, rms].
    nominal : Nominal
    huber : ndarray, shape (N,)
        Huber weights of the nominal's residual (whole recording).
    jacobian : ndarray, shape (N, p)
        The nominal's own directions.
    profile : Profile
        The training part's profile fit against those directions.
    prediction : ndarray, shape (N,)
        The current model: the nominal with the accepted effects, its directions re-fitted.
    sse : float
        Its training profile SSE.
    phases : ndarray of str, shape (N,), or None
        The drive's phases (localise.drive_phases), once known.
    context : Context or None
        What the candidates need to know about the recording, once known.
    """

    signals: Signals
    split: Split
    noise_rms: float
    nominal: Nominal
    huber: np.ndarray
    jacobian: np.ndarray
    profile: Profile
    prediction: np.ndarray
    sse: float
    phases: np.ndarray | None = None
    context: Context | None = None

    @classmethod
    def under(cls, signals: Signals, split: Split, noise_rms: float, nominal: Nominal, config: DiagnosisConfig,
              phases: np.ndarray | None = None, context: Context | None = None,
              explained: np.ndarray | None = None) -> "RecordingState":
        """The recording judged against ``nominal``: its Huber weights, Jacobian and training
        profile, and the current model = the nominal re-fitted in its own directions.

        ``explained`` (N,): what effects already known add to the nominal, taken off the
        residual the Huber weights are computed from (else the samples where those effects
        are largest would weigh least in their own estimate).
        """
        n_train = split.n_train
        residual = signals.y - nominal.prediction
        weighed = residual if explained is None else residual - explained
        r_train = residual[:n_train]
        lead = driven_from(signals.x, split.train, config.lead_margin)
        fitted = weighed[lead:n_train]
        # The Huber weights of the nominal's own refinement, so that with no effect the profile
        # re-fit moves the nominal by (almost) nothing.
        sigma = 1.4826 * float(np.median(np.abs(fitted - np.median(fitted)))) or 1.0
        huber = np.minimum(1.0, config.huber_k * sigma / np.maximum(np.abs(weighed), 1e-300))   # whole recording
        jacobian = nominal.jacobian()
        profile = Profile(r_train, jacobian[:n_train], huber[:n_train], slice(lead, n_train), config.profile_rcond,
                          nominal.gain_direction(n_train))
        d0 = profile.coefficients(np.zeros(n_train))
        e0 = profile.residual(np.zeros(n_train))
        return cls(signals, split, noise_rms, nominal, huber, jacobian, profile, nominal.prediction + jacobian @ d0,
                   float(e0 @ e0), phases, context)

    def with_nominal(self, nominal: Nominal, config: DiagnosisConfig, split: Split | None = None,
                     explained: np.ndarray | None = None) -> "RecordingState":
        """The same recording judged against another nominal (its current model the nominal's
        own), on ``split`` if given (see :meth:`under` for ``explained``).
        """
        return RecordingState.under(self.signals, split or self.split, self.noise_rms, nominal, config, self.phases,
                                    self.context, explained)

    def fits_apart(self, cands) -> bool:
        """Whether ``cands`` are fitted apart (:meth:`calibration_profile`, ``judge.fit_apart``)."""
        return bool(self.nominal.measured and any(c.apart for c in cands))

    @functools.cached_property
    def calibration_profile(self) -> Profile:
        """The training residual against the simulation's offset and gain alone, with equal
        weights: what a shift or a clip (``Candidate.apart``) of a simulation that is a
        measurement is fitted and judged beside, as a model-free check would measure it (and
        beside all its directions too, the training BIC choosing: ``judge.fit_apart``).

        Both runs are the same actuator: the simulation's surrogate directions mimic a lag
        (under a 20 Hz sine they took 99.7 % of a 4.4-sample lag's signature), and what they
        leave is too little, beside two runs' noise, to place it (4.15 samples, or 1.4 once a
        model identified on the recording had replaced the run). Without Huber weights: the
        run has noise of its own in every sample, and weights fixed where that noise peaks
        move against it as soon as the run is shifted, pulling the fit back to no shift (a
        5.9-sample lag between two copies of the shared recording was fitted at its bound,
        0.05 samples; with equal weights 6.0). Other effects keep them: without, a drift
        between those copies was fitted at a quarter of its slope, the samples where the two
        runs' switch-on steps differ by volts outweighing the rest.
        """
        n = self.split.n_train
        return Profile(self.y[:n] - self.nominal.prediction[:n], self.nominal.calibration_directions()[:n],
                       np.ones(n), self.profile.rows, self.profile.rcond, self.nominal.gain_direction(n))

    @functools.cached_property
    def equal_weight_profile(self) -> Profile:
        """The state's profile (all its directions) with equal weights: where ``judge.fit_apart``
        asks whether those directions earn their keep beside the calibration.
        """
        n = self.split.n_train
        return Profile(self.y[:n] - self.nominal.prediction[:n], self.jacobian[:n], np.ones(n), self.profile.rows,
                       self.profile.rcond, self.nominal.gain_direction(n))

    def with_model(self, prediction: np.ndarray, sse: float) -> "RecordingState":
        """The same nominal with another current model (effects accepted)."""
        return dataclasses.replace(self, prediction=prediction, sse=sse)

    def with_recording_facts(self, signals: Signals, config: DiagnosisConfig) -> "RecordingState":
        """The drive's phases and the candidates' context added (``signals``: with the coupling
        axis chosen). The output's range in the context is the nominal's, for good: the
        candidates' bounds do not move when the nominal is identified again.
        """
        phases = localise.drive_phases(signals.x, signals.sample_time)
        y0 = self.nominal.prediction
        dx = np.abs(np.diff(signals.x, prepend=signals.x[:1])) / signals.sample_time
        context = Context(
            sample_time=signals.sample_time, duration=float(self.split.n * signals.sample_time),
            # The fastest sample, steps included: a slew limit bites where the drive is fastest
            # (a drive of 3 ms steps left a 3000 V/s limit above a range cut at 1.2 x the rate
            # of its slower moves, and above its 99.9 % quantile).
            max_rate=float(np.max(dx)) or 1.0,
            move_rate=float(np.quantile(moving, 0.999)) if (moving := dx[phases != "step"]).size else 0.0,
            y_span=float(np.ptp(signals.y)), y_min=float(np.min(y0)), y_max=float(np.max(y0)),
            coupling_axis=signals.coupling_axis, coupled=signals.y_other,
            min_creep_time_constant=config.min_creep_time_constant,
            # (the model-free estimates read the training part alone)
            reading=signals.y[:self.split.n_train], nominal=y0[:self.split.n_train])
        return dataclasses.replace(self, signals=signals, phases=phases, context=context)

    # ------------------------------------------------------------------ reading it
    @property
    def y(self) -> np.ndarray:
        return self.signals.y

    @property
    def sample_time(self) -> float:
        return self.signals.sample_time

    @property
    def heldout(self) -> HeldOut:
        return HeldOut(self.y, self.split, self.noise_rms)

    def holdout_nrmse(self, prediction: np.ndarray) -> float:
        """NRMSE about the mean of ``prediction`` on the held-out part."""
        return self.heldout.nrmse(prediction)

    def train_score(self, before: np.ndarray, after: np.ndarray) -> float:
        """Relative fall of the NRMSE on the fitted training rows."""
        rows = self.profile.rows
        b = nrmse_centred(self.y[rows], before[rows])
        return 1.0 - nrmse_centred(self.y[rows], after[rows]) / b if b > 0 else 0.0
