# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Backfitting: the nominal identified again together with a passing candidate (:func:`backfit`).

A nominal identified on the recording has already bent its weights part of the way
towards what the recording has and it lacks (a free-weight MPI widens its loop and shifts
its creep, even takes another number of creep eigenvalues, to mimic a lag), so the
linearised profile under-estimates an effect (a 1-sample delay fitted at 0.84) and leaves
the nominal's distortion for later rounds to "explain" with effects that are not there.
Here the nominal is identified again (its creep eigenvalues selected again on the first
identification) with the candidate in place, and the candidate re-fitted on that nominal's
profile (with the accepted effects that stay signatures), until its signature moves by
less than ``backfit_tolerance`` of its size (:func:`signature_moved`):

- a drive-side effect that transforms the drive goes *inside* the nominal: N' is identified
  on E_theta[x] (the other effects' signatures taken off the output);
- every other candidate is backfitted: N' is identified on y - s_theta(N) (its own and the
  other effects' signatures on the current nominal taken off the output), and stays a
  signature on N'.

Every passing candidate of a round gets the same treatment, so none wins the round by it
alone. The trial then carries this model (``Trial.backfit``) and is judged again on the
held-out part against the model before the round; it stays the profile's if an
identification fails, a parameter ends at its bound, or it no longer passes.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .config import DiagnosisConfig
from .judge import Backfit, Trial, compare, fit_values, model
from .state import RecordingState, Split


def backfit(state: RecordingState, tr: Trial, free: list, config: DiagnosisConfig, progress=None) -> Trial:
    """``tr`` with the nominal identified again beside it (``tr.backfit`` set), or ``tr`` as it was.

    ``free``: the accepted effects that act as signatures on the nominal (name, candidate,
    values), held beside it and re-fitted on each new nominal.
    """
    progress = progress or (lambda msg: None)
    cand, ctx = tr.candidate, state.context
    inside_drive = cand.drive is not None
    x0 = state.nominal.x
    if inside_drive:
        # theta's signature on N_k = N(E_theta_k[x0]): N_k(E_theta[x0]) - N_k(E_theta_k[x0])
        # (a signature on N_k now, no transform of its drive to compose with another's)
        fitted_cand = dataclasses.replace(cand, signature=lambda nom, v, c, m: nom.surrogate_difference(
            cand.drive(v, c, x0[:m]), m), drive=None, linear=False)
    else:
        fitted_cand = cand
    cands = [fitted_cand, *(e.candidate for e in free)]
    values = {e.name: e.values for e in free}
    values[cand.name] = tr.values
    progress("identifying the nominal again " + ("with " + cand.name + " in its drive" if inside_drive
                                                 else "beside " + cand.name))
    try:
        values, candidate_state, stopped = alternate(
            state, cands, values, config, inside=fitted_cand if inside_drive else None,
            drive_of=(lambda v: cand.drive(v[cand.name], ctx, x0)) if inside_drive else None,
            label=cand.name if inside_drive else "")
        if stopped:
            return tr
        outside_spec = [(c.name, values[c.name]) for c in cands if c is not fitted_cand or not inside_drive]
        prediction, sse = model(candidate_state, outside_spec)
    except (ValueError, RuntimeError) as exc:
        progress(f"{cand.name}: the nominal could not be identified with it ({exc}); kept as a signature")
        return tr
    evidence = compare(state.heldout, state.prediction, prediction, 1.0, 1.0, 0, config)
    if not (evidence.p_value < config.alpha and evidence.score >= config.min_improvement):
        progress(f"{cand.name}: with the nominal identified again beside it the held-out error falls by "
                 f"{100 * evidence.score:.2f} % (p = {evidence.p_value:.2g}); kept as it was")
        return tr
    # (the training BIC stays the profile fit's: the re-identification has no comparable SSE)
    return dataclasses.replace(
        tr, values=values[cand.name], prediction=prediction, sse_train=sse,
        evidence=dataclasses.replace(evidence, delta_bic=tr.evidence.delta_bic),
        backfit=Backfit(candidate_state, inside_drive, {e.name: values[e.name] for e in free}))


def alternate(state: RecordingState, cands: list, values: dict, config: DiagnosisConfig, inside=None,
              drive_of=None, split: Split | None = None, label: str = "", eigenvalues: int | None = None):
    """Backfitting proper: the nominal identified again on ``split``'s training part (the
    state's unless given) with the signatures of ``cands`` (at ``values``, name -> values)
    taken off the output, and ``cands`` fitted again on its profile, until no signature moves
    by more than ``backfit_tolerance`` of its size (at most ``backfit_iterations`` times).

    ``inside``: the candidate folded into the drive, ``drive_of(values)`` giving that drive
    (it is no signature beside the nominal, and keeps the values it was identified with);
    ``eigenvalues``: the number of creep eigenvalues, else selected again on the first
    identification and kept. The Huber weights of each profile come from the residual beside
    the signatures held, so the samples where an effect is largest do not weigh least in its
    own estimate. A nominal that is not identified on the recording (the user's simulation)
    stays as it is: only the effects and those weights are iterated.

    Returns (values, the state under the last nominal, "" or why the iteration stopped short:
    a fit that failed, a parameter at its bound). Raises what the identification raises.
    """
    split = split or state.split
    n, ctx, y = split.n, state.context, state.signals.y
    base = state.nominal
    outside_of = [c for c in cands if c is not inside]
    nominal, current = base, state
    for _ in range(config.backfit_iterations):
        used = values
        outside = sum((c.signature(nominal, values[c.name], ctx, n) for c in outside_of), np.zeros(n))
        if base.reidentifiable:
            drive = drive_of(values) if drive_of is not None else base.x
            nominal = base.through(drive, y - outside, split.train, state.sample_time, label,
                                   n_eigenvalues=eigenvalues)
            eigenvalues = nominal.creep_eigenvalue_count
        beside = sum((c.signature(nominal, values[c.name], ctx, n) for c in outside_of), np.zeros(n))
        current = state.with_nominal(nominal, config, split, explained=beside)
        values, _, at_bound = fit_values(current, cands, [used], [], config)
        if values is None:
            return used, current, "the fit failed"
        if at_bound:
            return used, current, at_bound
        moved = signature_moved(current, outside_of, used, values)
        if inside is not None:
            # The drive's effect as the nominal now carries it is 0 at ``used``: its step is the
            # signature of the new values against the whole effect, N(E_new[x0]) - N(x0).
            m = split.n_train
            step = inside.signature(nominal, values[inside.name], ctx, m)
            whole = step - nominal.surrogate_difference(base.x[:m], m)
            size = float(np.linalg.norm(whole))
            moved = max(moved, float(np.linalg.norm(step)) / size if size > 0 else 0.0)
        if moved < config.backfit_tolerance:
            break
    if inside is not None:
        values = {**values, inside.name: used[inside.name]}      # the theta inside the last nominal
    return values, current, ""


def signature_moved(state: RecordingState, cands: list, before: dict, after: dict) -> float:
    """How far the candidates' signatures on ``state``'s nominal moved from the values
    ``before`` to ``after`` (name -> values): the largest ||s_after - s_before|| / ||s_after||
    over the candidates, on the training part.

    A measure without a unit, alike for a delay, a drift or a clipping level (a step in the
    parameters themselves is relative only for log-scaled ones: 0.02 V/s is no step for a
    drift of 0.04 V/s, and stopped its backfit after one identification).
    """
    n, ctx = state.split.n_train, state.context
    moved = 0.0
    for c in cands:
        s_after = c.signature(state.nominal, after[c.name], ctx, n)
        change = float(np.linalg.norm(s_after - c.signature(state.nominal, before[c.name], ctx, n)))
        size = float(np.linalg.norm(s_after))
        moved = max(moved, change / size if size > 0 else (0.0 if change == 0 else np.inf))
    return moved
