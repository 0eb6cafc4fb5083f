# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Several recordings of one stage in one diagnosis (:func:`run_joint`): one set of effects for all.

Multi-experiment identification, with the named physics. Every recording keeps its own
:class:`~.state.RecordingState`: its split, noise floor, nominal (its simulation, or its
own MPI) and that nominal's own directions (offset, gain, initial state). What the
recordings share is the stage: every effect's parameters are fitted once, on the training
parts of all recordings together, each recording's profile residual divided by its own
noise floor (a quiet recording weighs more than a noisy one, whatever its unit).

A candidate is judged three ways:

- **within each recording**: its held-out part, as a single diagnosis judges it;
- **jointly**: all held-out parts pooled (noise-normalised); this decides, with the same
  tests and thresholds as one recording (:func:`.judge.decide`);
- **across recordings**: fitted on the other recordings only, it predicts the held-out
  part of each one (fit on some drives, predict another). This is what tells the lags
  apart: a delay is the same time shift at every rate, a low-pass lags more at higher
  rates, rate-dependent hysteresis widens the loop without a shift, and fitted on a slow
  drive each predicts a fast one only if it is the right one. A candidate that makes any
  recording's held-out part significantly worse when fitted on the others is refused.

Forward selection as in :mod:`.selection` (the candidate the pooled held-out error ranks
first, the simplest among those it cannot tell apart), without re-identifying the nominal
beside an effect (:mod:`.backfit`): here an effect is a signature on each recording's
nominal, its own directions re-fitted.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from .candidates import Candidate, Context, by_name, pool as candidate_pool
from .config import DiagnosisConfig
from .forked import try_candidates
from .judge import (Evidence, compare, decide, effects_signature, least_squares_from_starts, phase_evidence,
                    scan_starts, signatures)
from .nominal.choice import choose_nominal
from .selection import report_params, simplest
from .shared_nominal import SharedDirections, calibrate_together
from .signals import Signals
from .state import RecordingState, Split
from .statistics import improvement_p_value, improvement_p_value_blocks, noise_floor


@dataclass(frozen=True, eq=False)
class JointTrial:
    """A candidate fitted on all recordings at once and judged on each, jointly and across them."""

    candidate: Candidate
    values: dict | None = None
    predictions: tuple = ()                 # per recording: the whole-recording prediction
    sse_train: float = float("nan")         # pooled, noise-normalised training SSE
    per_recording: tuple = ()               # per recording: Evidence on its held-out part
    cross: tuple = ()                       # per recording: Evidence when fitted on the others only
    evidence: Evidence = Evidence()         # pooled over the held-out parts
    at_bound: str = ""
    unconfirmable: str = ""
    passed: bool = False
    reason: str = ""
    held: tuple = ()                        # the effects accepted before, fitted again beside it: (name, values)

    @property
    def name(self) -> str:
        return self.candidate.name

    @property
    def score(self) -> float:
        return self.evidence.score


@dataclass(frozen=True, eq=False)
class JointReport:
    """What the joint diagnosis found (``to_dict`` is report.json)."""

    sources: tuple
    states: tuple                           # the final RecordingState of each recording
    nominal_states: tuple                   # each recording under its nominal alone
    nominal_kinds: tuple
    effects: tuple                          # accepted JointTrials, in order
    equivalent: dict                        # accepted name -> [names the pooled held-out part cannot tell from it]
    tried: dict                             # name -> last JointTrial
    seconds: float
    shared_gain: float | None = None        # the simulation's one gain for all recordings, or None
    directions_shared: bool = False         # the nominal's parameters shared (else each recording's own)

    @property
    def verdict(self) -> str:
        if not self.effects:
            return "no missing effect found in the recordings together"
        return "missing physics found in the recordings together: " + ", ".join(e.name for e in self.effects)

    def to_dict(self) -> dict:
        recordings = []
        for source, kind, nominal, final in zip(self.sources, self.nominal_kinds, self.nominal_states, self.states):
            recordings.append({"source": source, "nominal": kind, "samples": final.split.n,
                               "sample_time": final.sample_time, "noise_rms": final.noise_rms,
                               "nrmse_holdout_nominal": nominal.holdout_nrmse(nominal.prediction),
                               "nrmse_holdout_final": final.holdout_nrmse(final.prediction)})
        return {"verdict": self.verdict, "recordings": recordings,
                "nominal": {"shared_gain": self.shared_gain, "directions_shared": self.directions_shared},
                "effects": [dict(_trial_dict(e, self.states[0]), equivalent=self.equivalent.get(e.name, []))
                            for e in self.effects],
                "tried": {name: _trial_dict(tr, self.states[0]) for name, tr in self.tried.items()},
                "seconds": self.seconds}


def _trial_dict(tr: JointTrial, state: RecordingState) -> dict:
    return {"name": tr.name, "params": report_params(state, tr.name, tr.values) if tr.values else {},
            "joint_score": tr.score, "p_value": tr.evidence.p_value,
            "score_per_recording": [ev.score for ev in tr.per_recording],
            "score_across_recordings": [ev.score for ev in tr.cross],
            "passed": tr.passed, "reason": tr.reason}


# --------------------------------------------------------------------------- states
def recording_state(signals: Signals, axis: str, config: DiagnosisConfig, progress, jobs: int = 1
                    ) -> tuple[RecordingState, str]:
    """One recording under its nominal (as :func:`.diagnosis.run` builds it), and the nominal's kind."""
    split = Split.on_excitation(signals.x, config.train_fraction, config.min_train_travel)
    choice = choose_nominal(signals, split, axis, config, progress, jobs)
    noise = noise_floor(signals.y[split.train] - choice.nominal.prediction[split.train])
    state = RecordingState.under(signals, split, noise, choice.nominal, config)
    return state.with_recording_facts(signals, config), type(choice.nominal).__name__


def shared_context(states) -> Context:
    """The context the shared parameters' bounds come from: every recording's range inside it."""
    cs = [s.context for s in states]
    return dataclasses.replace(
        cs[0], duration=max(c.duration for c in cs), max_rate=max(c.max_rate for c in cs),
        move_rate=max(c.move_rate for c in cs), y_span=max(c.y_span for c in cs),
        y_min=min(c.y_min for c in cs), y_max=max(c.y_max for c in cs), coupling_axis="", coupled=None)


# --------------------------------------------------------------------------- fitting
def directions_of(states, config: DiagnosisConfig) -> dict:
    """The shared-directions profiles the fits need: over all recordings, and over each set of
    all but one (the across-recordings check); keyed by the tuple of indices.
    """
    everyone = tuple(range(len(states)))
    subsets = [everyone] + [tuple(j for j in everyone if j != i) for i in everyone]
    return {on: SharedDirections([states[i] for i in on], config.profile_rcond) for on in subsets}


def _train(s) -> int:
    return s.split.n_train


def fit_shared(states, directions: dict, cand: Candidate, held: list, config: DiagnosisConfig, ctx: Context,
               on=None):
    """``cand``'s parameters and those of the ``held`` effects ((name, values), their values the
    starts) by least squares over the recordings ``on`` (indices; all by default): the effects
    accepted before are fitted again beside each new one, since the first took part of what a
    later one explains. Returns ({name: values}, pooled SSE, at_bound) or (None,) * 3.
    """
    cands = [by_name(name) for name, _ in held] + [cand]
    starts = [{**dict(held), cand.name: start} for start in cand.starts(ctx)]
    return fit_shared_together(states, directions, cands, starts, config, ctx, on)


def fit_shared_together(states, directions: dict, cands: list[Candidate], starts: list[dict],
                        config: DiagnosisConfig, ctx: Context, on=None):
    """The parameters of every candidate of ``cands`` at once, from each start ({name: values}),
    shared by the recordings ``on``, the nominal's directions shared by them too
    (:class:`.shared_nominal.SharedDirections`): ({name: values}, pooled noise-normalised SSE,
    the parameters at a bound joined by "; "), or (None,) * 3.
    """
    on = tuple(range(len(states))) if on is None else tuple(on)
    profile = directions[on]
    chosen = [states[i] for i in on]
    params = [(c, p) for c in cands for p in c.params(ctx)]

    def values_of(z):
        out = {c.name: {} for c in cands}
        for (c, p), zi in zip(params, z):
            out[c.name][p.key] = p.from_z(zi)
        return out

    def residual(z):
        v = values_of(z)
        return profile.residual([effects_signature(st, [(c.name, v[c.name]) for c in cands], _train(st))
                                 for st in chosen])

    z_starts = [np.array([p.to_z(min(max(start[c.name][p.key], p.lower), p.upper)) for c, p in params])
                for start in starts]
    # One candidate alone is scanned over its whole range, as in a single recording's fit
    # (judge.fit_values); searched from the most promising starts only: the recordings together
    # cost as many fits again each.
    grid = scan_starts([p for _, p in params], config) if len(cands) == 1 else []
    best, at_bound = least_squares_from_starts(residual, [(c.name, p) for c, p in params], z_starts + grid, config,
                                               keep=config.joint_starts_searched)
    if best is None:
        return None, None, None
    return values_of(best.x), 2.0 * float(best.cost), "; ".join(at_bound)


def pooled(states, befores, afters, sse_before: float, sse_after: float, k: int, config: DiagnosisConfig
           ) -> Evidence:
    """The held-out parts of all recordings as one (each divided by its noise floor)."""
    def cat(arrays):
        return np.concatenate([a[s.split.holdout] / s.noise_rms for s, a in zip(states, arrays)])
    y, before, after = cat([s.y for s in states]), cat(befores), cat(afters)
    n = sum(s.split.n_train for s in states)
    bic = lambda sse, kk: n * math.log(max(sse, 1e-300) / n) + kk * math.log(n)   # noqa: E731
    rms = lambda vals: float(math.sqrt(np.mean(np.square(vals))))                 # noqa: E731
    return Evidence(nrmse_before=rms([s.holdout_nrmse(b) for s, b in zip(states, befores)]),
                    nrmse_after=rms([s.holdout_nrmse(a) for s, a in zip(states, afters)]),
                    p_value=improvement_p_value(y, before, after, 1.0),
                    block_p=improvement_p_value_blocks(y, before, after, config.holdout_blocks * len(states)),
                    delta_bic=bic(sse_after, k) - bic(sse_before, 0))


def joint_trial(states, directions: dict, cand: Candidate, held: list, config: DiagnosisConfig,
                ctx: Context) -> JointTrial:
    """``cand`` fitted on every recording's training part (the ``held`` effects again beside it),
    judged within, jointly and across.
    """
    reasons = [cand.unavailable(s.context) for s in states]
    if all(reasons):
        return JointTrial(cand, reason=f"not applicable: {reasons[0]}")
    values, sse, at_bound = fit_shared(states, directions, cand, held, config, ctx)
    if values is None:
        return JointTrial(cand, reason="fit failed from every start")
    refitted = tuple((name, values[name]) for name, _ in held)
    everyone = directions[tuple(range(len(states)))]
    predictions = tuple(everyone.predict(signatures(states, [*refitted, (cand.name, values[cand.name])])))
    k = len(cand.params(ctx))
    per = tuple(compare(s.heldout, s.prediction, p, s.sse, s.sse, k, config) for s, p in zip(states, predictions))
    sse_before = everyone.sse(signatures(states, held, _train))
    joint = pooled(states, [s.prediction for s in states], predictions, sse_before, sse, k, config)
    phase = [phase_evidence(s, cand, values[cand.name], s.prediction, p, config) for s, p in zip(states, predictions)]
    tr = decide(JointTrial(cand, values[cand.name], predictions, sse, per, (), joint, at_bound,
                           phase[0] if all(phase) else "", held=refitted), config)
    if not tr.passed:
        return tr
    # Across recordings only for what passed jointly (the fits cost as many joint fits again).
    cross = tuple(_across(states, directions, i, cand, held, config, ctx) for i in range(len(states)))
    tr = dataclasses.replace(tr, cross=cross)
    worse = [i for i, ev in enumerate(cross) if _clearly_worse(ev, config)]
    if worse:
        tr = dataclasses.replace(tr, passed=False, reason=(
            "fitted on the other recordings it predicts the held-out part of recording "
            + ", ".join(str(i + 1) for i in worse) + " worse: not one effect of the stage"))
    return tr


def _across(states, directions: dict, i: int, cand: Candidate, held: list, config: DiagnosisConfig,
            ctx: Context) -> Evidence:
    """``cand`` (and the held effects) fitted on every recording but ``i``, predicting recording
    ``i``'s held-out part (the nominal's directions re-fitted on all training parts).
    """
    others = tuple(j for j in range(len(states)) if j != i)
    values, _, _ = fit_shared(states, directions, cand, held, config, ctx, on=others)
    s = states[i]
    if values is None:
        return Evidence()
    effects = [(name, values[name]) for name, _ in held] + [(cand.name, values[cand.name])]
    prediction = directions[tuple(range(len(states)))].predict(signatures(states, effects))[i]
    return compare(s.heldout, s.prediction, prediction, s.sse, s.sse, 0, config)


def _clearly_worse(ev: Evidence, config: DiagnosisConfig) -> bool:
    """The held-out NRMSE rises by more than an accepted effect must lower it."""
    return math.isfinite(ev.nrmse_after) and ev.score < -config.min_improvement


# --------------------------------------------------------------------------- selection
def _choose(passing: list[JointTrial], states, ctx: Context, config: DiagnosisConfig):
    """The best by the pooled held-out error, the simplest among those it cannot tell from it."""
    top = max(passing, key=lambda tr: tr.score)

    def tied(tr):
        if tr is top:
            return True
        closer = 1.0 - top.evidence.nrmse_after / tr.evidence.nrmse_after < config.min_improvement
        return closer or pooled(states, tr.predictions, top.predictions, 0.0, 0.0, 0, config).p_value \
            >= config.equivalence_p
    group = [tr for tr in passing if tied(tr)]
    best = simplest(group, lambda tr: len(tr.candidate.params(ctx)))
    return best, [tr.name for tr in group if tr is not best]


def select_jointly(states: list[RecordingState], config: DiagnosisConfig, progress=None, jobs: int = 1):
    """Forward selection over every candidate with parameters shared by the recordings; a
    round's candidates on ``jobs`` forked processes.
    """
    progress = progress or (lambda msg: None)
    ctx = shared_context(states)
    directions = directions_of(states, config)
    states = nominal_states = with_models(states, directions, [])
    accepted, equivalent, tried = [], {}, {}
    pool = candidate_pool()
    for round_no in range(config.max_effects):
        progress(f"joint round {round_no + 1}: {len(pool)} candidates on {len(states)} recordings")
        held = [(e.name, e.values) for e in accepted]
        round_trials = try_candidates(_joint_trial_of, (states, directions, held, config, ctx), pool, jobs,
                                      progress)
        tried.update((tr.name, tr) for tr in round_trials)
        passing = [tr for tr in round_trials if tr.passed]
        if not passing:
            break
        best, tied = _choose(passing, states, ctx, config)
        tried[best.name] = dataclasses.replace(best, reason="accepted")
        for tr in passing:
            if tr is not best:
                tried[tr.name] = dataclasses.replace(tr, reason=(
                    f"as good as {best.name} on the pooled held-out parts (equivalent)" if tr.name in tied
                    else f"passes, but explains less than {best.name}; tried again next round"))
        # The effects accepted before take the values they were fitted again with beside it.
        again = dict(best.held)
        accepted = [dataclasses.replace(e, values=again.get(e.name, e.values)) for e in accepted]
        tried.update((e.name, e) for e in accepted)
        accepted.append(tried[best.name])
        equivalent[best.name] = tied
        states = with_models(states, directions, [(e.name, e.values) for e in accepted])
        pool = [tr.candidate for tr in round_trials if tr.name != best.name and tr.name not in tied
                and tr.values is not None and tr.evidence.p_value < config.retry_p]
        if not pool:
            break
    shared = directions[tuple(range(len(states)))].shared
    return states, accepted, equivalent, tried, nominal_states, shared


def with_models(states, directions: dict, effects: list) -> list[RecordingState]:
    """The states with ``effects`` as their current model, the nominal's directions re-fitted
    jointly; each state's SSE its share of the pooled training residual (in its own unit).
    """
    everyone = directions[tuple(range(len(states)))]
    full = signatures(states, effects)
    predictions = everyone.predict(full)
    parts = everyone.residual_parts([sig[:_train(s)] for s, sig in zip(states, full)])
    return [s.with_model(p, float(e @ e) * s.noise_rms ** 2) for s, p, e in zip(states, predictions, parts)]


def _joint_trial_of(states, directions: dict, held: list, config: DiagnosisConfig, ctx: Context,
                    cand: Candidate) -> JointTrial:
    return joint_trial(states, directions, cand, held, config, ctx)


def run_joint(signals_list: list[Signals], axis: str = "x", config: DiagnosisConfig = DiagnosisConfig(),
              sources=None, progress=None, jobs: int = 1) -> JointReport:
    """Diagnose several recordings of one stage together (see the module's docstring)."""
    t0 = time.perf_counter()
    progress = progress or (lambda msg: None)
    if len(signals_list) < 2:
        raise ValueError("a joint diagnosis needs at least two recordings")
    built = []
    for i, signals in enumerate(signals_list):
        progress(f"recording {i + 1} of {len(signals_list)}: its nominal")
        built.append(recording_state(signals, axis, config, progress, jobs))
    # One stage: the user's simulation under one gain for all recordings, its directions shared.
    calibrated, gain = calibrate_together([s for s, _ in built], config)
    states, accepted, equivalent, tried, nominal_states, shared = select_jointly(calibrated, config, progress, jobs)
    return JointReport(tuple(sources or (f"recording {i + 1}" for i in range(len(states)))), tuple(states),
                       tuple(nominal_states), tuple(k for _, k in built), tuple(accepted), equivalent, tried,
                       time.perf_counter() - t0, gain, shared)
