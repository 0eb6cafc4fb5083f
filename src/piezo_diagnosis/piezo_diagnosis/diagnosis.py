# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Locate, name, fit, prove: the steps of one diagnosis in order (:func:`run`, :class:`Diagnosis`).

1. Nominal (:mod:`.nominal.choice`): with a simulation, the simulation itself (gain and
   offset calibrated on the training part; a surrogate of the simulator carries drive-side
   effects); without one, the free-weight MPI identified on the training part; the stage
   model re-calibrated, or a free-weight MPI, where it predicts the held-out part
   significantly better (then the hysteresis model itself is a finding). A plain
   play-operator fit is the baseline every verdict must beat.
2. Localise the residual (:mod:`.localise`: phases of the drive, amplitude and rate bins,
   spectrum, coherence with the drive, lag).
3. Forward selection (:mod:`.selection`): each candidate effect fitted on the training part
   together with the nominal's own directions (:mod:`.profile`, :mod:`.judge`), with the
   nominal identified again beside it where it was identified on the recording
   (:mod:`.backfit`), and accepted only if, on the held-out part no fit has seen, the error
   drops significantly and clearly, the training BIC agrees and its parameters are not at a
   bound. Candidates the held-out data cannot tell from the winner are equivalent.
4. Review (:mod:`.review`): the accepted effects estimated on the whole recording, the
   candidates the held-out part could not confirm, the effects those may stand in for.
5. Verdict (:mod:`.verdict`) and the report (:mod:`.report`), with the drive that would settle
   what it leaves tied (:mod:`.experiment_design`).
"""
from __future__ import annotations

import dataclasses
import time

from .config import DiagnosisConfig
from .experiment_design import design
from .localise import where
from .nominal.choice import choose_nominal
from .nominal.plain import plain_play_baseline
from .report import Predictions, Report, build_report
from .review import estimate_on_whole_recording, mark_stand_ins, unconfirmed
from .selection import choose_coupling_axis, select
from .signals import Signals
from .state import RecordingState, Split
from .statistics import noise_floor
from .verdict import conclude


def run(signals: Signals, axis: str = "x", config: DiagnosisConfig = DiagnosisConfig(), jobs: int = 1,
        progress=None) -> Report:
    """Diagnose ``signals`` (a recording of ``axis``, with or without its simulation)."""
    t0 = time.perf_counter()
    progress = progress or (lambda msg: None)
    split = Split.on_excitation(signals.x, config.train_fraction, config.min_train_travel)
    train = split.train
    progress("nominal model: " + ("the simulation, and a free-weight MPI of the recording" if signals.y_sim is not
                                  None else "a free-weight MPI identified on the training part"))
    choice = choose_nominal(signals, split, axis, config, progress, jobs)
    plain = plain_play_baseline(signals.x, signals.y, train, config.lead_margin)
    noise = noise_floor(signals.y[train] - choice.nominal.prediction[train])
    state = RecordingState.under(signals, split, noise, choice.nominal, config)
    nominal_prediction = state.prediction         # the nominal re-fitted in its own directions
    if signals.others and len(signals.others) > 1:
        signals, explained = choose_coupling_axis(state)
        progress("coupling axis: " + ", ".join(f"{a} explains {v:.3g}" for a, v in explained.items())
                 + f"; cross_coupling is tried on {signals.coupling_axis}")
    state = state.with_recording_facts(signals, config)
    localisation = where(signals.t, signals.x, signals.y - choice.nominal.prediction, state.phases,
                         choice.nominal.prediction, signals.sample_time, config.flag_ratio * noise)

    selection = select(state, config, jobs, progress)
    effects = estimate_on_whole_recording(selection, config, progress)
    possible = unconfirmed(selection, config)
    effects = mark_stand_ins(selection, effects, possible, config)
    conclusion = conclude(selection.state, effects, possible, choice.finding, selection.state.prediction,
                          nominal_prediction, plain, config)
    predictions = Predictions(signals, split.holdout, nominal_prediction, conclusion.final_prediction, plain)
    report = build_report(axis, choice, selection, conclusion, possible, predictions, localisation,
                          time.perf_counter() - t0)
    # The experiment that would settle what this recording left tied.
    return dataclasses.replace(report, next_experiment=design(signals.x, signals.sample_time, report.effects,
                                                              report.unconfirmed))


class Diagnosis:
    """The diagnosis as an estimator (scikit-learn style): ``Diagnosis(...).fit(signals, axis)``
    returns itself with the :class:`~.report.Report` as ``report_``.

    Parameters
    ----------
    config : DiagnosisConfig
    progress : callable, optional
        ``progress(message)`` for every step.
    jobs : int
        Processes for the candidates' fits within a round.
    """

    def __init__(self, config: DiagnosisConfig = DiagnosisConfig(), progress=None, jobs: int = 1):
        self.config = config
        self.progress = progress
        self.jobs = max(1, int(jobs))

    def fit(self, signals: Signals, axis: str = "x") -> "Diagnosis":
        self.report_ = run(signals, axis, self.config, self.jobs, self.progress)
        return self
