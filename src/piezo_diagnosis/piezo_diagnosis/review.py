# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""After the selection: the accepted effects estimated on the whole recording, the candidates
the held-out part can neither confirm nor refute, and the effects those may stand in for.
"""
from __future__ import annotations

import dataclasses

from .candidates import separating_drive
from .config import DiagnosisConfig
from .judge import model, trial
from .profile import Profile
from .selection import Effect, Selection, fit_jointly, fixed_spec, free, report_params

#: What would decide an unconfirmed candidate (see :func:`unconfirmed`).
UNCONFIRMED_DRIVE = ("a recording whose held-out part has what its training part had (steps, a second frequency, "
                     "other amplitudes), or a longer record: the training part supports this effect, the held-out "
                     "drive cannot tell it from the hysteresis loop")


def estimate_on_whole_recording(selection: Selection, config: DiagnosisConfig, progress=None) -> list[Effect]:
    """Selection on the split, estimation on all of it: the accepted effects' parameters
    re-fitted together on the whole driven recording (the profile over every row), from
    their training-part values.

    The held-out part decided *which* effects are there; what it holds about their size
    (a drift's slope over the later seconds, a lag seen at other amplitudes) should not be
    thrown away once that decision is made. The verdicts, every held-out error and the
    figures stay those of the training-part fit; report.json gives both estimates
    (``params``: whole recording, ``params_training``), and sim_params.yaml the first. An
    estimate at a bound, or a fit that fails, keeps the training-part values.
    """
    state, effects = selection.state, selection.effects
    if not effects:
        return effects
    progress = progress or (lambda msg: None)
    n = state.split.n
    progress("estimating the accepted effects' parameters on the whole recording")
    whole = Profile(state.y - state.nominal.prediction, state.jacobian, state.huber,
                    slice(state.profile.rows.start, n), config.profile_rcond)
    held = free(effects)
    values, _, at_bound = fit_jointly(state, held, config, whole) if held else ({}, 0.0, "")
    kept = "the fit failed" if values is None else at_bound
    out = []
    for e in effects:
        if e.inside_nominal:
            estimated_on, params = "training part, the nominal identified again with it in its drive", e.params
        elif kept:
            estimated_on, params = f"training part (on the whole recording {kept})", e.params
        else:
            estimated_on, params = "whole recording", report_params(state, e.name, values[e.name])
        out.append(dataclasses.replace(e, params=params, params_training=e.params, estimated_on=estimated_on))
    return out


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
