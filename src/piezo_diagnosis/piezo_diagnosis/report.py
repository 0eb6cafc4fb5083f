# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What a diagnosis found, as one object (:class:`Report`), built from the results of its steps."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .nominal.choice import NominalChoice
from .selection import Effect, Selection, report_params
from .signals import Signals
from .verdict import Conclusion

METRIC = "NRMSE about the mean on the held-out part: ||y - y_hat|| / ||y - mean(y)||"


def _clean(obj):
    """JSON-safe: numpy scalars to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


@dataclass(frozen=True, eq=False)
class Predictions:
    """The recording and the models' predictions behind the figures, shape (N,) each."""

    signals: Signals
    holdout: slice
    nominal: np.ndarray                       # the nominal re-fitted in its own directions
    final: np.ndarray                         # with the reported effects
    plain: np.ndarray                         # the plain play-operator fit


@dataclass(frozen=True, eq=False)
class Report:
    """The diagnosis of one recording. ``to_dict()`` is report.json (docs/diagnosis.md lists every field).

    ``effects`` are the accepted effects, each a dict with its ``name``, ``params`` and the
    held-out errors before and after it; ``verdict`` says it in one line; ``predictions``,
    ``localisation`` and ``mpi_weights`` are what the figures and weights.yaml are made of;
    ``nominal_model`` is the model of the stage the effects were judged against (its final
    identification; ``nominal`` describes the first).
    """

    axis: str
    verdict: str
    effects: list
    hysteresis_model: dict | None
    withheld_effects: list
    unconfirmed: list
    candidates: list
    segments: list
    holdout: dict
    noise_rms: float
    nominal: dict
    baseline: dict
    final: dict
    elapsed_s: float
    sim_as_given: dict | None
    predictions: Predictions = field(repr=False)
    localisation: dict = field(repr=False)
    nominal_model: object = field(default=None, repr=False)   # the Nominal the effects were judged against
    mpi_weights: object = field(default=None, repr=False)     # MPIWeights: the best free-weight MPI of the recording
    mpi_name: str = ""
    mpi_nrmse_holdout: float = float("nan")
    #: The drive that would settle the report's ties (experiment_design.Design), or None.
    next_experiment: object = field(default=None, repr=False)

    @property
    def mismatch(self) -> bool:
        return bool(self.effects)

    @property
    def coupling_axis(self) -> str:
        return self.predictions.signals.coupling_axis

    def to_dict(self) -> dict:
        """report.json: JSON-safe (NaN and inf as None)."""
        out = {"axis": self.axis, "mismatch": self.mismatch, "verdict": self.verdict, "effects": self.effects,
               "hysteresis_model": self.hysteresis_model, "withheld_effects": self.withheld_effects,
               "unconfirmed": self.unconfirmed, "candidates": self.candidates, "segments": self.segments,
               "holdout": self.holdout, "metric": METRIC, "noise_rms": self.noise_rms, "nominal": self.nominal,
               "baseline": self.baseline, "final": self.final, "elapsed_s": self.elapsed_s}
        if self.sim_as_given is not None:
            out["sim_as_given"] = self.sim_as_given
        if self.next_experiment is not None:
            out["next_experiment"] = self.next_experiment.to_dict()
        return _clean(out)


def evidence_sentence(tr) -> str:
    """What supports an accepted effect, in the report's words."""
    ev = tr.evidence
    text = (f"the held-out error falls by {100 * ev.score:.1f} % (p = {ev.p_value:.2g} against the sensor noise, "
            f"{ev.block_p:.2g} over blocks of the held-out part), training BIC change {ev.delta_bic:+.4g}")
    return text + (f"; it shows {tr.shown}" if tr.shown else "")


def effect_entry(e: Effect) -> dict:
    """One accepted effect as report.json gives it."""
    tr = e.trial
    out = {"name": e.name, "side": tr.candidate.side, "params": e.params, "nrmse_before": tr.nrmse_before,
           "nrmse_after": tr.nrmse_after, "p_value": tr.p_value, "chosen_by": tr.chosen_by,
           "nominal_identified_again": tr.backfit is not None, "inside_nominal": tr.inside_nominal,
           "equivalent": list(e.equivalent), "evidence": evidence_sentence(tr)}
    if e.params_training is not None:
        out["params_training"] = e.params_training
        out["estimated_on"] = e.estimated_on
    return out


def build_report(axis: str, choice: NominalChoice, selection: Selection, conclusion: Conclusion,
                 possible: list[dict], predictions: Predictions, localisation: dict, elapsed_s: float) -> Report:
    """The report of a diagnosis from what its steps returned."""
    state = selection.state
    current = {e.name: e.values for e in selection.effects}     # accepted: their values now
    candidates = sorted(
        ({"name": name, "score": tr.score, "accepted": tr.reason == "accepted", "reason": tr.reason,
          "p_value": tr.p_value, "block_p": tr.evidence.block_p, "nrmse_before": tr.nrmse_before,
          "nrmse_after": tr.nrmse_after, "delta_bic": tr.delta_bic,
          "params": report_params(state, name, current.get(name, tr.values)) if tr.values else {}}
         for name, tr in selection.trials.items()), key=lambda c: -c["score"])
    t = predictions.signals.t
    ho = predictions.holdout
    hysteresis = choice.trial
    nominal = {"name": choice.nominal.name, "nrmse_holdout": state.holdout_nrmse(predictions.nominal),
               "identified_again_through": [e.name for e in selection.effects if e.inside_nominal],
               "options": choice.options,
               "hysteresis_trial": {"nrmse_before": hysteresis.nrmse_before, "nrmse_after": hysteresis.nrmse_after,
                                    "p_value": hysteresis.p_value, "decision": hysteresis.reason or "accepted"},
               **state.nominal.describe()}
    return Report(
        axis=axis, verdict=conclusion.verdict, effects=[effect_entry(e) for e in conclusion.effects],
        hysteresis_model=choice.finding, withheld_effects=[effect_entry(e) for e in conclusion.withheld],
        unconfirmed=possible, candidates=candidates,
        segments=[{k: s[k] for k in ("t_start", "t_end", "phase", "residual_rms", "flagged")}
                  for s in localisation["segments"]],
        holdout={"t_start": float(t[ho.start]), "t_end": float(t[-1])}, noise_rms=state.noise_rms, nominal=nominal,
        baseline={"plain_play_nrmse_holdout": conclusion.plain_nrmse},
        final={"nrmse_holdout": state.holdout_nrmse(conclusion.final_prediction),
               "residual_rms_over_noise": conclusion.residual_ratio, "ljung_box_p": conclusion.ljung_box_p},
        elapsed_s=elapsed_s,
        sim_as_given=None if choice.sim_as_given is None else {"nrmse_holdout": choice.sim_as_given},
        predictions=predictions, localisation=localisation, nominal_model=state.nominal,
        mpi_weights=choice.mpi.weights, mpi_name=choice.mpi.name,
        mpi_nrmse_holdout=float(choice.options[choice.mpi_key]["nrmse_holdout"]))
