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
profile (with the accepted effects that stay signatures), until its parameters move by
less than ``backfit_tolerance``:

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
from .state import RecordingState


def backfit(state: RecordingState, tr: Trial, free: list, config: DiagnosisConfig, progress=None) -> Trial:
    """``tr`` with the nominal identified again beside it (``tr.backfit`` set), or ``tr`` as it was.

    ``free``: the accepted effects that act as signatures on the nominal (name, candidate,
    values), held beside it and re-fitted on each new nominal.
    """
    progress = progress or (lambda msg: None)
    cand, ctx, sig = tr.candidate, state.context, state.signals
    inside_drive = cand.drive is not None
    base, x0 = state.nominal, state.nominal.x
    n = state.split.n
    if inside_drive:
        # theta's signature on N_k = N(E_theta_k[x0]): N_k(E_theta[x0]) - N_k(E_theta_k[x0])
        fitted_cand = dataclasses.replace(cand, signature=lambda nom, v, c, m: nom.surrogate_difference(
            cand.drive(v, c, x0[:m]), m))
    else:
        fitted_cand = cand
    cands = [fitted_cand, *(e.candidate for e in free)]
    values = {e.name: e.values for e in free}
    values[cand.name] = tr.values
    nominal, used, eigenvalues = base, None, None     # (selected again on the first identification only)
    progress("identifying the nominal again " + ("with " + cand.name + " in its drive" if inside_drive
                                                 else "beside " + cand.name))
    try:
        for _ in range(config.backfit_iterations):
            used = values
            # The output without the signatures that stay outside the nominal, on the current nominal.
            outside = np.zeros(n)
            for c in cands:
                if c is not fitted_cand or not inside_drive:
                    outside += c.signature(nominal, values[c.name], ctx, n)
            drive = cand.drive(values[cand.name], ctx, x0) if inside_drive else x0
            nominal = base.through(drive, sig.y - outside, state.split.train, state.sample_time,
                                   cand.name if inside_drive else "", n_eigenvalues=eigenvalues)
            eigenvalues = nominal.creep_eigenvalue_count
            candidate_state = state.with_nominal(nominal, config)
            values, _, at_bound = fit_values(candidate_state, cands, [values], np.zeros(state.split.n_train), config)
            if values is None or at_bound:
                return tr
            step = max(abs(p.to_z(values[c.name][p.key]) - p.to_z(used[c.name][p.key]))
                       for c in cands for p in c.params(ctx))
            if step < config.backfit_tolerance:
                break
        if inside_drive:
            values[cand.name] = used[cand.name]          # the theta inside N'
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
