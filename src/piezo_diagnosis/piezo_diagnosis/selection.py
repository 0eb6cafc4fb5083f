# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Forward selection: round by round the candidate that explains most, until none passes (:func:`select`).

Each round tries every remaining candidate on top of the effects accepted so far
(:func:`~.judge.trials`); the passing ones are identified again beside the nominal where it
was identified on the recording (:func:`~.backfit.backfit`); the one the held-out part ranks
first is accepted, or, among those it cannot tell from it, the simplest (:func:`choose`).
Candidates that improved but lost are tried again in the next round.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis.physics import separating_drive

from .backfit import backfit
from .candidates import Candidate, by_name, keys, pool as candidate_pool
from .config import DiagnosisConfig
from .judge import Trial, fit_values, model, trials
from .signals import Signals
from .state import RecordingState
from .statistics import improvement_p_value, relocated_noise_rms


@dataclass(frozen=True, eq=False)
class Effect:
    """An accepted effect as it stands: the trial that accepted it and its values now.

    ``values`` are the training-part values the model holds it at (re-fitted when later
    effects are accepted or the nominal is identified again); ``params`` is what the report
    says, computed when ``values`` were (on the nominal they were fitted on).
    """

    trial: Trial
    values: dict
    params: dict
    equivalent: tuple = ()                    # report entries of the candidates it cannot be told from
    params_training: dict | None = None       # after the whole-recording estimate: the training part's
    estimated_on: str = ""

    @property
    def name(self) -> str:
        return self.trial.name

    @property
    def candidate(self) -> Candidate:
        return self.trial.candidate

    @property
    def inside_nominal(self) -> bool:
        return self.trial.inside_nominal


@dataclass(frozen=True, eq=False)
class Selection:
    """What forward selection ended with."""

    state: RecordingState                     # the final nominal and model
    effects: list = field(default_factory=list)    # [Effect], in the order accepted
    trials: dict = field(default_factory=dict)     # name -> the last Trial of every candidate tried


def report_params(state: RecordingState, name: str, values: dict) -> dict:
    """An effect's parameters as report.json gives them (on ``state``'s nominal)."""
    if name == "saturation":
        # Clipping level in the recording's frame, and its distance from the output at the
        # drive's centre (the stage's symmetric saturation_limit).
        level = float(values["limit"]) + calibration_shift_at_clip(state, values)
        ctx = state.context
        return {"limit": abs(level - state.nominal.output_centre), "level": level,
                "side": "upper" if level > 0.5 * (ctx.y_min + ctx.y_max) else "lower"}
    if name == "cross_coupling":
        return {"gain": float(values["gain"]), "axis": state.signals.coupling_axis}
    return {k: float(values[k]) for k in keys(name)}


def calibration_shift_at_clip(state: RecordingState, values: dict) -> float:
    """How far the offset and gain fitted beside a saturation of a simulation that is a
    measurement (``judge.fit_apart``) move the output where it starts to clip; 0 elsewhere.

    The saturation clips the calibrated surrogate at ``limit``, and the offset d0 and the gain
    d1 along the surrogate fitted beside it move the clipped output too: the level in the
    recording's frame is limit + d0 + d1 s, s the surrogate where its calibrated output reaches
    the limit. Between two copies of the shared recording the limit alone lay 6-19 % of the
    clip's depth too deep (17.90 um for 18.154 concealed; 18.144 with the shift). The effects
    held beside it are left out of this fit of d.
    """
    cand = by_name("saturation")
    nominal = state.nominal
    if not state.fits_apart([cand]) or not nominal.gain:
        return 0.0
    n = state.split.n_train
    d = state.calibration_profile.coefficients(cand.signature(nominal, values, state.context, n))
    return float(d[0] + d[1] * (float(values["limit"]) - nominal.offset) / nominal.gain)


def free(effects: list[Effect]) -> list[Effect]:
    """The accepted effects that act as signatures on the nominal (not folded into it)."""
    return [e for e in effects if not e.inside_nominal]


def fixed_spec(effects: list[Effect]) -> list[tuple[str, dict]]:
    """(name, values) of the effects held while others are tried."""
    return [(e.name, e.values) for e in free(effects)]


def choose_coupling_axis(state: RecordingState) -> tuple[Signals, dict]:
    """The signals with the other axis whose output explains most of the training residual
    beyond the nominal's own directions (a gain on it, as the cross_coupling candidate fits),
    and what each axis explains; that candidate is then judged on it like any other.
    """
    sig, n_train = state.signals, state.split.n_train
    e0 = state.profile.residual(np.zeros(n_train))

    def explained(y_other: np.ndarray) -> float:
        s = y_other[:n_train] - np.mean(y_other[:n_train])
        q = e0 - state.profile.residual(s)          # the whitened, projected signature
        qq = float(q @ q)
        return float(q @ e0) ** 2 / qq if qq > 0 else 0.0
    scores = {a: explained(y) for a, y in sig.others.items()}
    best = max(scores, key=scores.get)
    return dataclasses.replace(sig, y_other=sig.others[best], coupling_axis=best), scores


def equivalents(state: RecordingState, best: Trial, passing: list[Trial], config: DiagnosisConfig) -> list[Trial]:
    """Passing candidates the winner does not beat on the held-out part: not significantly
    (p >= equivalence_p), or by less than the margin an accepted effect must gain
    (min_improvement): against a structured residual the noise-based test calls a 0.2 %
    difference significant, and a margin too small to accept an effect is too small to
    prefer one. On a simulation that is a measurement the test allows for the run's noise a
    shift carries with it (:func:`relocated_noise`).
    """
    ho = state.split.holdout
    out = []
    for tr in passing:
        if tr is best:
            continue
        p = improvement_p_value(state.y[ho], tr.prediction[ho], best.prediction[ho], state.noise_rms,
                                relocated_noise(state, tr, best))
        closer = 1.0 - best.nrmse_after / tr.nrmse_after < config.min_improvement
        if (p >= config.equivalence_p or closer) and alike(state.prediction[ho], tr.prediction[ho],
                                                            best.prediction[ho], config.alike_cosine):
            out.append(tr)
    return out


def alike(before: np.ndarray, a: np.ndarray, b: np.ndarray, min_cosine: float) -> bool:
    """Whether predictions ``a`` and ``b`` change ``before`` (shape (n,) each) alike: the two
    changes point the same way (cosine at least ``min_cosine``). Two candidates that explain as much but
    different things are not alternatives: on the shared recording a 1.9 kHz amplifier
    low-pass (the switch-on step it rounds) and a concealed 4.4 ms delay (a lag held out)
    explained as much, the delay was called the low-pass' equivalent and never tried again.
    """
    da, db = a - before, b - before
    norms = float(np.linalg.norm(da)) * float(np.linalg.norm(db))
    return norms > 0 and float(da @ db) >= min_cosine * norms


def relocated_noise(state: RecordingState, a: Trial, b: Trial) -> float:
    """The noise of a simulation that is a measurement that trials ``a`` and ``b`` carry
    relocated against each other (``statistics.relocated_noise_rms``): a shift
    (``Candidate.shift``) moves the run's noise with it, every other effect acts through its
    noise-free surrogate and leaves it where it is. 0 for a simulation that is a model.
    """
    own = state.nominal.own_noise_rms if state.nominal.measured else 0.0
    if not own > 0:
        return 0.0
    lag = lambda tr: tr.values.get("delay_s", 0.0) / state.sample_time if tr.candidate.shift else 0.0  # noqa: E731
    return relocated_noise_rms(own, lag(a) - lag(b))


def simplest(group: list, n_params) -> object:
    """Among trials the held-out part cannot tell apart, the one named: fewest parameters (a
    delay's one against a resonance's two), then the held-out error (the single and the joint
    diagnosis alike). A held-out tie is no evidence for the richer model; the training BIC
    does not break it either: against a residual the nominal leaves structured it is
    overconfident (the own family's case 0, a 6.7 x noise delay: a resonance 11 lower in BIC,
    held-out equal to four digits; with its designed experiment beside it, a 1.9 ms delay
    0.2 % ahead held out lost to a low-pass by the BIC).
    """
    return min(group, key=lambda tr: (n_params(tr), -tr.score))


def choose(state: RecordingState, passing: list[Trial], config: DiagnosisConfig) -> tuple[Trial, list[Trial]]:
    """The round's effect and the passing candidates equivalent to it: the held-out part ranks
    the candidates, those it cannot tell from the best are equivalent (:func:`equivalents`),
    and among that group the :func:`simplest` is named.
    """
    top = max(passing, key=lambda tr: tr.score)
    group = [top, *equivalents(state, top, passing, config)]
    best = simplest(group, lambda tr: len(tr.candidate.params(state.context)))
    chosen_by = "held-out error" if best is top else (
        f"fewest parameters among candidates the held-out part cannot tell apart "
        f"({top.name} held-out {top.nrmse_after:.4g}, this {best.nrmse_after:.4g})")
    return dataclasses.replace(best, chosen_by=chosen_by), [tr for tr in group if tr is not best]


def fit_jointly(state: RecordingState, effects: list[Effect], config: DiagnosisConfig):
    """The effects' parameters fitted together on the state's training part, from their current values."""
    start = {e.name: e.values for e in effects}
    return fit_values(state, [e.candidate for e in effects], [start], [], config)


def refit_jointly(state: RecordingState, effects: list[Effect], config: DiagnosisConfig, progress
                  ) -> tuple[list[Effect], RecordingState]:
    """Screening held the earlier effects at the values of their round: refit all together
    (those folded into the nominal are in it already). A joint fit that pushes a parameter to
    its bound, or does not lower the SSE of the last round, keeps the rounds' values.
    """
    progress("refitting the accepted effects together")
    held = free(effects)
    values, _, at_bound = fit_jointly(state, held, config)
    if values is None or at_bound:
        return effects, state
    prediction, sse = model(state, [(e.name, values[e.name]) for e in held])     # (on the state's profile)
    if sse >= held[-1].trial.sse_train:
        return effects, state
    refitted = [dataclasses.replace(e, values=values[e.name], params=report_params(state, e.name, values[e.name]))
                if e in held else e for e in effects]
    return refitted, state.with_model(prediction, sse)


def _accept(state: RecordingState, best: Trial, equivalent: list[Trial], effects: list[Effect],
            config: DiagnosisConfig, progress) -> tuple[list[Effect], RecordingState]:
    """``effects`` with ``best`` accepted, and the state after it."""
    if best.backfit is not None:
        # The candidates are judged against N' from now on (with the effect inside it, for a drive transform).
        state = best.backfit.state.with_model(best.prediction, best.sse_train)
        others = best.backfit.others
        effects = [dataclasses.replace(e, values=others[e.name], params=report_params(state, e.name, others[e.name]))
                   if e.name in others else e for e in effects]
        effects = [*effects, _effect(state, best, best.values, equivalent)]
    else:
        state = state.with_model(best.prediction, best.sse_train)
        effects = [*effects, _effect(state, best, best.values, equivalent)]
        if len(free(effects)) > 1:
            effects, state = refit_jointly(state, effects, config, progress)
    return effects, state


def _effect(state: RecordingState, tr: Trial, values: dict, equivalent: list[Trial]) -> Effect:
    return Effect(tr, values, report_params(state, tr.name, values), tuple(
        {"name": e.name, "params": report_params(state, e.name, e.values), "nrmse_after": e.nrmse_after,
         "separating_drive": separating_drive(tr.name, e.name)} for e in equivalent))


def select(state: RecordingState, config: DiagnosisConfig, jobs: int = 1, progress=None) -> Selection:
    """Forward selection on ``state`` (its nominal, its current model) over every candidate."""
    progress = progress or (lambda msg: None)
    effects: list[Effect] = []
    tried: dict[str, Trial] = {}
    pool = candidate_pool()
    for round_no in range(config.max_effects):
        progress(f"round {round_no + 1}: {len(pool)} candidates")
        round_trials = trials(state, pool, fixed_spec(effects), config, jobs, progress)
        if state.nominal.reidentifiable:
            # (in this process: forked workers ran these identifications 2-5 x slower)
            round_trials = [backfit(state, tr, free(effects), config, progress) if tr.passed else tr
                            for tr in round_trials]
        passing = [tr for tr in round_trials if tr.passed]
        if not passing:
            tried.update((tr.name, tr) for tr in round_trials)
            break
        best, equivalent = choose(state, passing, config)
        best = dataclasses.replace(best, reason="accepted")
        decided = {best.name: best}
        for tr in passing:
            if tr.name != best.name:
                decided[tr.name] = dataclasses.replace(tr, reason=(
                    "as good as " + best.name + " on the held-out data (equivalent)" if tr in equivalent else
                    f"passes, but explains less than {best.name}; tried again next round"))
        round_trials = [decided.get(tr.name, tr) for tr in round_trials]
        tried.update((tr.name, tr) for tr in round_trials)
        effects, state = _accept(state, best, equivalent, effects, config, progress)
        tied = {tr.name for tr in equivalent}
        pool = [tr.candidate for tr in round_trials if tr.name != best.name and tr.prediction is not None
                and tr.p_value < config.retry_p and tr.name not in tied]
        if not pool:
            break
    return Selection(state, effects, tried)
