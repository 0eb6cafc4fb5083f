# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""After the selection: the accepted effects estimated on the whole recording, the candidates
the held-out part can neither confirm nor refute, and the effects those may stand in for.
"""
from __future__ import annotations

import dataclasses

from piezo_hysteresis.physics import separating_drive

from .backfit import alternate
from .config import DiagnosisConfig
from .judge import model, trial
from .selection import Effect, Selection, fixed_spec, free, report_params
from .state import RecordingState, Split

#: What would decide an unconfirmed candidate (see :func:`unconfirmed`).
UNCONFIRMED_DRIVE = ("a recording whose held-out part has what its training part had (steps, a second frequency, "
                     "other amplitudes), or a longer record: the training part supports this effect, the held-out "
                     "drive cannot tell it from the hysteresis loop")


def estimate_on_whole_recording(selection: Selection, config: DiagnosisConfig, progress=None) -> list[Effect]:
    """Selection on the split, estimation on all of it: the accepted effects' parameters
    re-fitted together on the whole driven recording, from their training-part values.

    The held-out part decided *which* effects are there; what it holds about their size
    (a drift's slope over the later seconds, a lag seen at other amplitudes) should not be
    thrown away once that decision is made. A nominal identified on the recording is
    identified again on all of it beside them (:func:`identified_on_whole`): the one
    identified on the training part alone has bent towards what that part shows of them (a
    free-weight MPI followed 58 % of a drift's slope over 3 s of a 1 Hz sine, and nothing of
    it over the whole recording). The verdicts, every held-out error and the figures stay
    those of the training-part fit; report.json gives both estimates (``params``: whole
    recording, ``params_training``), and sim_params.yaml the first. An estimate at a bound,
    or a fit that fails, keeps the training-part values.
    """
    state, effects = selection.state, selection.effects
    if not effects:
        return effects
    progress = progress or (lambda msg: None)
    progress("estimating the accepted effects' parameters on the whole recording")
    held = free(effects)
    values, kept, whole = identified_on_whole(state, held, config) if held else ({}, "", state)
    out = []
    for e in effects:
        if e.inside_nominal:
            estimated_on, params = "training part, the nominal identified again with it in its drive", e.params
        elif kept:
            estimated_on, params = f"training part (on the whole recording {kept})", e.params
        else:
            estimated_on = "whole recording" + (", the nominal identified again on all of it beside the effects"
                                                if state.nominal.reidentifiable else "")
            params = report_params(whole, e.name, values[e.name])
        out.append(dataclasses.replace(e, params=params, params_training=e.params, estimated_on=estimated_on))
    return out


def identified_on_whole(state: RecordingState, held: list[Effect], config: DiagnosisConfig):
    """Backfitting on the whole recording (``backfit.alternate``): the nominal identified again
    on all of it beside the held effects (its drive, with any effect folded into it, and its
    number of creep eigenvalues kept), the effects re-fitted on its profile; a simulation is
    not identified again, but its profile's Huber weights are those of the residual beside the
    effects (from the nominal's own residual they down-weighted a drift's later samples, and
    left concealed drifts 13-20 % short between two copies of the shared recording).

    (Re-fitting the effects beside an offset alone, as plain alternating least squares would,
    took a drift's estimate 1-2 % closer on the shared recording but left a concealed 4.4 ms
    delay at its training value, 3.9 ms: a free-weight MPI identified again beside a lag
    under a sine widens its loop by what is left of it. The profile's directions let the
    delay move, to 4.7 ms.)

    Returns (values by effect name, why the training values are kept or "", the state of the
    last nominal).
    """
    values = {e.name: e.values for e in held}
    try:
        values, whole, stopped = alternate(state, [e.candidate for e in held], values, config,
                                           split=Split(state.split.n, state.split.n),
                                           eigenvalues=state.nominal.creep_eigenvalue_count)
    except (ValueError, RuntimeError) as exc:
        return values, f"the nominal could not be identified on it ({exc})", state
    return values, stopped, whole


def unconfirmed(selection: Selection, config: DiagnosisConfig) -> list[dict]:
    """Candidates the training part supports as strongly as an accepted effect must (its
    NRMSE falls by the margin, the BIC agrees, no parameter at a bound) while the held-out
    part neither confirms nor refutes them (its NRMSE moves by less than the margin).

    Typical of a drive whose only informative event lies in the training part: under a
    steady one-tone sine a lag (delay, low-pass, resonance) is a wider loop, and only the
    switch-on transient tells them apart. They are reported as possible, never as found,
    strongest training evidence first, with the drive that would decide.
    """
    taken = {e.name for e in selection.effects}
    out = []
    for name, tr in selection.trials.items():
        if name in taken or tr.passed or tr.prediction is None or tr.at_bound:
            continue                 # (no prediction: not applicable, or the fit failed)
        if tr.train_score >= config.min_improvement and tr.delta_bic <= -config.bic_margin \
                and (abs(tr.score) < config.min_improvement or (tr.unconfirmable and tr.score > 0)):
            out.append(tr)
    out.sort(key=lambda tr: tr.delta_bic)
    return [{"name": tr.name, "params": report_params(selection.state, tr.name, tr.values),
             "train_nrmse_fall": tr.train_score, "delta_bic": tr.delta_bic, "heldout_nrmse_fall": tr.score,
             "deciding_drive": (f"a held-out part where the drive rests after moves ({tr.unconfirmable})"
                                if tr.unconfirmable else UNCONFIRMED_DRIVE)} for tr in out]


def mark_stand_ins(selection: Selection, effects: list[Effect], possible: list[dict], config: DiagnosisConfig
                   ) -> list[Effect]:
    """``effects`` with the strongest unconfirmed candidate listed as an equivalent of every
    accepted effect that no longer passes on top of it.

    Such an effect explains what that candidate explains: the held-out part confirms the
    effect, the training part prefers the candidate, and this drive cannot tell them apart.
    The candidate is added to the effect's equivalents (``unconfirmed``: true), with the
    drive that would separate them; the effect stays reported.

    (Moving such effects to the unconfirmed ones instead was tried on the semi-real study:
    it removed one false alarm and one right name, the same situation both times.)
    """
    if not (effects and possible):
        return effects
    state = selection.state
    top = selection.trials[possible[0]["name"]]
    held = fixed_spec(selection.effects)
    out = []
    for e in effects:
        if e.inside_nominal:
            out.append(e)            # (folded into the nominal: it has no signature to test again)
            continue
        fixed = [(top.name, top.values), *((name, values) for name, values in held if name != e.name)]
        again = trial(state, e.candidate, fixed, config, base=model(state, fixed))
        if again.passed:
            out.append(e)
            continue
        out.append(dataclasses.replace(e, equivalent=(*e.equivalent, {
            "name": top.name, "params": report_params(state, top.name, top.values),
            "nrmse_after": top.nrmse_after, "unconfirmed": True, "heldout_nrmse_fall_on_top": again.score,
            "separating_drive": separating_drive(e.name, top.name)})))
    return out
