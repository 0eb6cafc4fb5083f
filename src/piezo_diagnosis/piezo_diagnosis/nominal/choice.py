# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Which model the effects are judged against, and whether the hysteresis model itself is the mismatch.

The candidates that may stand for the stage are fitted on the training part: the
free-weight MPI, the project's stage model of the axis re-calibrated, and the user's
simulation (or, without one, a richer MPI). The one predicting the held-out part best is
the nominal if it beats the reference (the simulation; the paper's 11/11 MPI without one)
as an effect must: otherwise the reference stays. A simulation is judged re-fitted in its
own directions, and another model replaces it only if it also beats the simulation with the
one candidate effect that helps it most: a missing lag makes any simulation look worse than a
model identified on the recording, which absorbs part of it. A simulation that is a
measurement (a second real run, or a simulator that adds sensor noise) is compared without
its own noise: a noise-free model would beat it by that noise alone. A free-weight model
that wins is a finding of its own (the simulation's hysteresis differs from the
recording's, or the loop needs more operators); the stage model re-calibrated is parameter
mismatch, not physics.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..candidates import Candidate
from ..config import DiagnosisConfig
from ..judge import Trial, compare, decide
from ..signals import Signals
from ..state import HeldOut, RecordingState, Split
from ..statistics import noise_floor
from .mpi import MPINominal
from .protocol import Nominal
from .sim import SimNominal
from .stage import StageNominal

#: The pseudo-candidate of the nominal choice: the hysteresis model as the named physics.
HYSTERESIS_MODEL = Candidate("hysteresis_model", "model", lambda c: [], lambda c: [], None)


@dataclass(frozen=True, eq=False)
class NominalChoice:
    """The nominal chosen, and what was weighed to choose it."""

    nominal: Nominal
    finding: dict | None                      # the hysteresis model as the mismatch, or None
    trial: Trial                              # the challenger against the reference (report.json hysteresis_trial)
    options: dict                             # key -> {"name", "nrmse_holdout"} of every model fitted
    mpi: MPINominal                           # the best free-weight MPI (weights.yaml)
    mpi_key: str
    sim_as_given: float | None                # held-out NRMSE of the simulation as given, or None


def choose_nominal(signals: Signals, split: Split, axis: str, config: DiagnosisConfig, progress=None,
                   jobs: int = 1) -> NominalChoice:
    """Fit the models that may stand for the stage on the training part and choose among them."""
    progress = progress or (lambda msg: None)
    train = split.train
    x, y, ts = signals.x, signals.y, signals.sample_time
    mpi_options = {"min_creep_time_constant": config.min_creep_time_constant, "lead_margin": config.lead_margin}
    progress("fitting the nominal candidates: free-weight MPI, the project's stage model"
             + (", the simulation" if signals.y_sim is not None else ", a richer MPI"))
    options = {"mpi": MPINominal.fit(x, y, train, ts, **mpi_options)}
    try:
        options["stage"] = StageNominal.fit(x, y, train, ts, axis)
    except (ValueError, RuntimeError) as exc:            # a recording the stage family cannot fit at all
        progress(f"stage model not fitted: {exc}")
    sim_as_given = None
    # Judged against the free-weight MPI's noise floor: the nominal's own is not known before it is chosen.
    heldout = HeldOut(y, split, noise_floor(y[train] - options["mpi"].prediction[train]))
    holdout_nrmse = heldout.nrmse
    if signals.y_sim is not None:
        options["sim"] = SimNominal.fit(x, y, signals.y_sim, train, ts, axis=axis,
                                        measured_above=config.sim_noise_share, **mpi_options)
        sim_as_given = holdout_nrmse(signals.y_sim)
    else:
        options["mpi21"] = MPINominal.fit(x, y, train, ts, n_play=21, n_superposition=21,
                                          n_eigenvalues=options["mpi"].weights.structure.n_eigenvalues,
                                          **mpi_options)
    reference = "sim" if signals.y_sim is not None else "mpi"
    # Each model as it is judged: identified models as identified; the user's simulation
    # re-fitted in its own directions (gain, offset, its surrogate's weights), so that
    # ordinary parameter mismatch does not count against it.
    judged = {k: o.prediction for k, o in options.items()}
    sim_state = None
    if reference == "sim":
        sim_state = RecordingState.under(signals, split, heldout.noise_rms, options["sim"], config)
        judged["sim"] = sim_state.prediction
    summary = {k: {"name": o.name, "nrmse_holdout": holdout_nrmse(judged[k])} for k, o in options.items()}
    # The best free-weight MPI of the recording, for the weights file (the compensator's initial_weights).
    mpi_key = min((k for k in ("mpi21", "mpi") if k in options), key=lambda k: summary[k]["nrmse_holdout"])
    best = min(options, key=lambda k: summary[k]["nrmse_holdout"])
    base, challenger = options[reference], options[best]
    r_base = y[train] - judged[reference][train]
    r_ch = y[train] - judged[best][train]
    extra = max(1, challenger.jacobian(slice(0, 2)).shape[1] - base.jacobian(slice(0, 2)).shape[1])
    # A simulation with noise of its own (a second real run, or a simulator adding sensor
    # noise) is compared without it: a noise-free model would beat it by that noise alone.
    own = base.own_noise_rms if reference == "sim" and base.measured else 0.0
    evidence = compare(heldout, judged[reference], judged[best], float(r_base @ r_base),
                       float(r_ch @ r_ch), extra, config, before_noise_rms=own)
    tr = Trial(HYSTERESIS_MODEL, {}, judged[best], evidence=evidence)
    chosen = dict(options=summary, mpi=options[mpi_key], mpi_key=mpi_key, sim_as_given=sim_as_given)
    if best == reference:
        name = base.name.split(" (")[0]
        reason = f"{name if name.startswith('the ') else 'the ' + name} predicts the held-out part best"
        return NominalChoice(base, None, _with_reason(tr, reason), **chosen)
    tr = decide(tr, config)
    if not tr.passed:
        return NominalChoice(base, None, tr, **chosen)
    if reference == "sim":
        rival = best_single_effect(sim_state.with_recording_facts(signals, config), config, jobs, progress)
        if rival is not None:
            r_rival = y[train] - rival.prediction[train]
            extra_rival = max(1, extra - len(rival.values))
            against = decide(Trial(HYSTERESIS_MODEL, {}, judged[best], evidence=compare(
                heldout, rival.prediction, judged[best], float(r_rival @ r_rival), float(r_ch @ r_ch), extra_rival,
                config, before_noise_rms=own)), config)
            if not against.passed:
                # A missing lag makes any simulation look worse than a model identified on the
                # recording, which absorbs part of it: that is no finding about the hysteresis.
                return NominalChoice(base, None, _with_reason(tr, (
                    f"the simulation stays: the {challenger.name} predicts the held-out part better than the "
                    f"simulation alone (NRMSE {evidence.nrmse_after:.4g} vs {evidence.nrmse_before:.4g}), but not "
                    f"better than the simulation with {rival.name} ({against.nrmse_after:.4g} vs "
                    f"{against.nrmse_before:.4g}: {against.reason}); it would absorb part of that effect")), **chosen)
    if best == "stage":
        # The same family with other parameters: re-calibration, not missing physics.
        return NominalChoice(challenger, None, _with_reason(
            tr, "accepted: the stage model re-calibrated on the recording (parameter mismatch, not physics)"), **chosen)
    label = ("the simulation's hysteresis (or creep) differs from the recording's: a free-weight MPI identified "
             "on the recording predicts it better, also than the simulation with any one effect"
             if reference == "sim" else
             "the loop shape needs more operators than the paper's 11/11: an MPI with 21 play and 21 "
             "superposition operators predicts it better")
    finding = {"name": "hysteresis_model", "explanation": label, "nrmse_before": evidence.nrmse_before,
               "nrmse_after": evidence.nrmse_after, "p_value": evidence.p_value, "nominal_before": base.name,
               "nominal_after": challenger.name}
    return NominalChoice(challenger, finding, tr, **chosen)


def best_single_effect(state: RecordingState, config: DiagnosisConfig, jobs: int = 1, progress=None
                       ) -> Trial | None:
    """The candidate effect that, alone on the simulation (``state``: the recording under it),
    predicts the held-out part best (it passed its own tests), or None: what another model must
    beat before it replaces the user's.
    """
    from ..candidates import pool
    from ..judge import trials
    (progress or (lambda msg: None))("is the simulation worse only for want of one effect? trying each on it")
    passing = [tr for tr in trials(state, pool(), [], config, jobs) if tr.passed]
    return max(passing, key=lambda tr: tr.score) if passing else None


def _with_reason(tr: Trial, reason: str) -> Trial:
    return dataclasses.replace(tr, reason=reason)
