"""Locate, name, fit, prove: the mismatch diagnosis as one estimator (``fit()`` returns self).

1. Re-calibrate the nominal stage model (MPI + creep) on the training part, so that plain
   parameter mismatch is not reported as missing physics.
2. Localise its residual (phases of the drive, amplitude and rate bins, spectrum,
   coherence with the drive, lag).
3. Forward selection: fit every candidate effect on top of the accepted ones (nominal
   parameters re-fitted alongside) and accept the best one only if, on the held-out
   part no fit has seen, the error drops significantly (against the sensor noise) and
   clearly, the training BIC agrees, and its parameters are not stuck at a bound. Repeat
   on the new residual; stop when nothing passes.
"""
from __future__ import annotations

import dataclasses
import math
import multiprocessing
import time
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis import nrmse
from piezo_hysteresis.effects import STAGE_FIELDS
from piezo_hysteresis.stage import DEFAULT_AXES, AxisParameters

from . import localise
from .candidates import BY_NAME, CANDIDATES, Candidate, Context
from .model import INPUT_FIELDS, FitResult, StageModel, fit, nominal_free
from .signals import Signals
from .statistics import improvement_p_value, ljung_box_p, noise_floor


@dataclass(frozen=True)
class DiagnosisConfig:
    """Decision thresholds, fixed before any blind case was run (not tuned on its scores)."""

    train_fraction: float = 0.65
    alpha: float = 1e-3                 # per-test significance (several candidates per round)
    min_improvement: float = 0.01       # held-out NRMSE must fall by at least 1 %
    bic_margin: float = 10.0            # training BIC must fall by at least this
    max_effects: int = 3
    bound_tolerance: float = 1e-3       # fraction of a bound interval counted as "at the bound"
    structure_ratio: float = 1.5        # residual rms / noise floor above which structure is reported


@dataclass
class Trial:
    candidate: Candidate
    fit: FitResult | None
    nrmse_before: float = float("nan")
    nrmse_after: float = float("nan")
    p_value: float = 1.0
    delta_bic: float = float("nan")
    passed: bool = False
    reason: str = ""

    @property
    def score(self) -> float:
        """Relative fall of the held-out NRMSE (0.3 = 30 % lower)."""
        if not (self.nrmse_before > 0 and math.isfinite(self.nrmse_after)):
            return 0.0
        return 1.0 - self.nrmse_after / self.nrmse_before


def base_parameters(axis: str, sig: Signals) -> AxisParameters:
    """The project's stage model of that axis at the recording's sample time and drive range."""
    base = DEFAULT_AXES.get(axis, DEFAULT_AXES["x"])
    x_max = float(np.max(np.abs(sig.x)))
    lo, hi = base.input_min_v, base.input_max_v
    decay = base.hysteresis_decay_v
    if x_max > max(abs(lo), abs(hi)):
        # Another amplifier range (a lab recording at +-150 V): the play density scales with it.
        decay *= x_max / max(abs(lo), abs(hi))
        lo, hi = -x_max, x_max
    return dataclasses.replace(base, sample_time_s=sig.sample_time, input_min_v=lo, input_max_v=hi,
                               hysteresis_decay_v=decay, sensor_noise=0.0, adc_bits=32)


_ACTIVE: "Diagnosis | None" = None      # the diagnosis a forked worker runs trials for


def _trial_in_worker(job):
    name, accepted_names, current = job
    tr = _ACTIVE._trial(BY_NAME[name], [BY_NAME[a] for a in accepted_names], current)
    return name, dataclasses.replace(tr, candidate=None)


class Diagnosis:
    """Mismatch diagnosis of a recording against the simulated stage.

    Fitted attributes: ``nominal_`` (FitResult), ``final_`` (FitResult with the accepted
    effects), ``effects_`` (list of dict), ``trials_`` (last Trial per candidate),
    ``noise_rms_``, ``phases_``, ``localisation_``, ``holdout_`` (slice), ``verdict_``.
    """

    def __init__(self, config: DiagnosisConfig = DiagnosisConfig(), progress=None, jobs: int = 1):
        self.config = config
        self.progress = progress or (lambda msg: None)
        self.jobs = max(1, int(jobs))

    def _trials(self, pool: list[Candidate], accepted: list[Candidate], current: FitResult) -> list[Trial]:
        """Every candidate of the round; on ``jobs`` forked processes (each trial is independent)."""
        global _ACTIVE
        if self.jobs == 1 or len(pool) == 1 or "fork" not in multiprocessing.get_all_start_methods():
            out = []
            for cand in pool:
                self.progress(f"trying {cand.name}")
                out.append(self._trial(cand, accepted, current))
            return out
        _ACTIVE = self
        try:
            jobs = [(c.name, [a.name for a in accepted], current) for c in pool]
            with multiprocessing.get_context("fork").Pool(self.jobs) as workers:
                done = {}
                for name, tr in workers.imap_unordered(_trial_in_worker, jobs):
                    self.progress(f"tried {name}")
                    done[name] = dataclasses.replace(tr, candidate=BY_NAME[name])
        finally:
            _ACTIVE = None
        return [done[c.name] for c in pool]

    # ------------------------------------------------------------------ helpers
    def _holdout_nrmse(self, prediction: np.ndarray) -> float:
        return nrmse(self.y_[self.holdout_], prediction[self.holdout_])

    def _at_bound(self, fitted: FitResult, free) -> str:
        for f in free:
            v = fitted.values_[f.field]
            lo, hi = f.bounds_z()
            z = f.to_z(v)
            tol = self.config.bound_tolerance * (hi - lo)
            if z <= lo + tol or z >= hi - tol:
                return f"{f.field} = {v:.4g} is at its bound [{f.lower:.4g}, {f.upper:.4g}]"
        return ""

    def _fit_with(self, candidates: list[Candidate], values: dict, starts: dict | None = None,
                  held: dict | None = None, max_nfev: int = 60) -> tuple[FitResult, list]:
        """Fit the nominal parameters and those of ``candidates``; ``held`` fields stay fixed."""
        free = list(self.nominal_free_)
        fixed = dict(held or {})
        for c in candidates:
            free += c.free(self.context_)
            fixed.update(c.fixed(self.context_))
        start = {**values, **(starts or {})}
        return fit(self.model_, self.y_, self.train_, free, start, fixed=fixed, max_nfev=max_nfev), free

    def _held(self, accepted: list[Candidate], fitted: FitResult) -> dict:
        """The accepted effects' fields at their fitted values (held while a new candidate is screened)."""
        held = {}
        for c in accepted:
            for f in c.free(self.context_):
                held[f.field] = getattr(fitted.params_, f.field)
            held.update(c.fixed(self.context_))
        return held

    def _ranked_starts(self, cand: Candidate, values: dict) -> list[dict]:
        """Start values to fit from: every grid point for an output-side effect (its fits are
        cheap), for an input-side one the points with the lowest training error (others
        held), one more than the candidate has parameters."""
        fixed = cand.fixed(self.context_)
        starts = cand.starts(self.context_)
        approx = any(f.field in INPUT_FIELDS for f in cand.free(self.context_))
        scored = []
        for s in starts:
            try:
                p = self.model_.params({**values, **fixed, **s})
                r = (self.model_.output(p, self.train_.stop, approximate_creep=approx, fast=True)[self.train_]
                     - self.y_[self.train_])
            except ValueError:
                continue
            scored.append((float(r @ r), s))
        scored.sort(key=lambda item: item[0])
        if not approx:
            return [s for _, s in scored] or starts[:1]
        keep = 1 + len(cand.free(self.context_))
        return [s for _, s in scored[:keep]] or starts[:1]

    def _trial(self, cand: Candidate, accepted: list[Candidate], current: FitResult) -> Trial:
        reason = cand.unavailable(self.context_)
        if reason:
            return Trial(cand, None, reason=f"not applicable: {reason}")
        values = {f.field: getattr(current.params_, f.field) for f in self.nominal_free_}
        held = self._held(accepted, current)
        try:
            fitted = None
            for start in self._ranked_starts(cand, {**values, **held}):
                trial_fit, free = self._fit_with([cand], values, start, held=held)
                if fitted is None or trial_fit.sse_train_ < fitted.sse_train_:
                    fitted = trial_fit
            if accepted and fitted.bic_ - current.bic_ < -self.config.bic_margin:
                # Promising on the training data: free the accepted effects too, since holding
                # them at the values of their round (fitted without this candidate) biases both.
                joint, _ = self._fit_with(accepted + [cand], {**values, **fitted.values_, **held},
                                          held={k: v for k, v in held.items() if k == "coupling_axis"},
                                          max_nfev=40)
                if joint.sse_train_ < fitted.sse_train_:
                    fitted = joint
        except ValueError as exc:
            return Trial(cand, None, reason=f"fit failed: {exc}")
        tr = Trial(cand, fitted)
        tr.nrmse_before = self._holdout_nrmse(current.prediction_)
        tr.nrmse_after = self._holdout_nrmse(fitted.prediction_)
        tr.p_value = improvement_p_value(self.y_[self.holdout_], current.prediction_[self.holdout_],
                                         fitted.prediction_[self.holdout_], self.noise_rms_)
        tr.delta_bic = fitted.bic_ - current.bic_
        bound = self._at_bound(fitted, cand.free(self.context_))
        cfg = self.config
        if not fitted.success_:
            tr.reason = f"fit did not converge: {fitted.message_}"
        elif bound:
            tr.reason = f"not physical: {bound}"
        elif tr.p_value >= cfg.alpha:
            tr.reason = f"held-out error does not fall significantly (p = {tr.p_value:.2g} >= {cfg.alpha:g})"
        elif tr.score < cfg.min_improvement:
            tr.reason = f"held-out NRMSE falls by only {100 * tr.score:.2f} % (< {100 * cfg.min_improvement:g} %)"
        elif tr.delta_bic > -cfg.bic_margin:
            tr.reason = f"the information criterion disagrees (training BIC change {tr.delta_bic:+.1f})"
        else:
            tr.passed = True
        return tr

    # ------------------------------------------------------------------ fit
    def fit(self, sig: Signals, axis: str = "x") -> "Diagnosis":
        cfg = self.config
        t0 = time.perf_counter()
        self.signals_ = sig
        self.y_ = sig.y
        self.sample_time_ = sig.sample_time
        n = sig.y.shape[0]
        n_train = int(round(cfg.train_fraction * n))
        self.train_, self.holdout_ = slice(0, n_train), slice(n_train, n)
        base = base_parameters(axis, sig)
        self.model_ = StageModel(base, sig.x, sig.coupled_um)
        # Start: the axis' defaults with stroke and offset scaled to the recording.
        y_def = self.model_.output(base, n_train)
        k, c = np.linalg.lstsq(np.column_stack([y_def, np.ones(n_train)]), sig.y[:n_train], rcond=None)[0]
        k = k if k > 0 else 1.0
        self.nominal_free_ = nominal_free(base, float(np.ptp(sig.y)))
        start = {f.field: getattr(base, f.field) for f in self.nominal_free_}
        start.update(stroke_um=base.stroke_um * k, sensor_offset=c)
        self.progress("calibrating the nominal model (MPI + creep) on the training part")
        self.nominal_ = fit(self.model_, sig.y, self.train_, self.nominal_free_, start, max_nfev=100)
        residual = sig.y - self.nominal_.prediction_
        self.noise_rms_ = noise_floor(residual[self.train_])
        dx = np.abs(np.diff(sig.x, prepend=sig.x[:1])) / sig.sample_time
        self.phases_ = localise.drive_phases(sig.x, sig.sample_time)
        offset = self.nominal_.values_["sensor_offset"]
        self.context_ = Context(
            sample_time=sig.sample_time, duration=float(n * sig.sample_time),
            max_rate=float(np.quantile(dx[self.phases_ != "step"], 0.999)) or 1.0,
            y_span=float(np.ptp(sig.y)), y_peak=float(np.max(np.abs(self.nominal_.prediction_ - offset))),
            coupling_axis=sig.coupling_axis)
        self.localisation_ = self._localise(residual, dx)

        accepted: list[Candidate] = []
        current = self.nominal_
        self.trials_: dict[str, Trial] = {}
        self.effects_: list[dict] = []
        pool = list(CANDIDATES)
        for round_no in range(cfg.max_effects):
            self.progress(f"round {round_no + 1}: {len(pool)} candidates")
            trials = self._trials(pool, accepted, current)
            for tr in trials:
                self.trials_[tr.candidate.name] = tr
            passing = [tr for tr in trials if tr.passed]
            if not passing:
                break
            best = max(passing, key=lambda tr: tr.score)
            for tr in passing:
                if tr is not best:
                    tr.reason = f"passes, but explains less than {best.candidate.name}; tried again next round"
            best.reason = "accepted"
            accepted.append(best.candidate)
            self.effects_.append(self._effect_entry(best))
            current = best.fit
            if len(accepted) > 1:
                current = self._refit_jointly(accepted, current)
            # Candidates that did not come near significance are not refitted again.
            pool = [tr.candidate for tr in trials if tr is not best and tr.fit is not None and tr.p_value < 0.05]
            if not pool:
                break
        self.final_ = current
        self.accepted_ = accepted
        final_res = sig.y - current.prediction_
        ho = self.holdout_
        rms = float(np.sqrt(np.mean(final_res[ho] ** 2)))
        self.residual_ratio_ = rms / self.noise_rms_ if self.noise_rms_ > 0 else math.inf
        decim = max(1, int(round(0.01 / sig.sample_time)))
        self.ljung_box_p_ = ljung_box_p(final_res[ho], decimate=decim)
        structured = self.residual_ratio_ > cfg.structure_ratio
        if self.effects_:
            self.verdict_ = ("mismatch: " + ", ".join(e["name"] for e in self.effects_)
                             + ("; structure remains that no candidate explains" if structured else ""))
        else:
            self.verdict_ = ("structured residual that no candidate explains" if structured
                             else "no significant mismatch")
        self.elapsed_s_ = time.perf_counter() - t0
        return self

    def _refit_jointly(self, accepted: list[Candidate], current: FitResult) -> FitResult:
        """Screening held the earlier effects at the values of their round; refit all together
        (training data only), so the next round starts from an unbiased residual."""
        self.progress("refitting the accepted effects together")
        values = {f.field: getattr(current.params_, f.field) for f in self.nominal_free_}
        joint, _ = self._fit_with(accepted, {**values, **self._held(accepted, current)}, max_nfev=40)
        best = joint if joint.sse_train_ < current.sse_train_ else current
        # The reported parameters of every accepted effect are those of the fit carried on.
        for entry, cand in zip(self.effects_, accepted):
            entry["params"] = cand.report_params(best.params_.__dict__)
            entry["params_std"] = {k: best.std_.get(STAGE_FIELDS[(cand.name, k)], float("nan"))
                                   for k in entry["params"]}
        return best

    def _effect_entry(self, tr: Trial) -> dict:
        cand = tr.candidate
        params = cand.report_params({**tr.fit.params_.__dict__})
        std = {k: tr.fit.std_.get(STAGE_FIELDS[(cand.name, k)], float("nan")) for k in params}
        return {"name": cand.name, "params": params, "params_std": std, "nrmse_before": tr.nrmse_before,
                "nrmse_after": tr.nrmse_after, "p_value": tr.p_value}

    def _localise(self, residual: np.ndarray, rate: np.ndarray) -> dict:
        sig = self.signals_
        labels = self.phases_
        segs = localise.segments(sig.t, labels, residual)
        flag = 3.0 * self.noise_rms_
        for s in segs:
            s["flagged"] = bool(s["residual_rms"] > flag)
        ydot = np.gradient(self.nominal_.prediction_)
        return {
            "segments": segs,
            "by_phase": localise.by_phase(labels, residual),
            "by_amplitude": localise.binned_rms(np.abs(sig.x), residual),
            "by_rate": localise.binned_rms(rate, residual),
            "spectrum": localise.spectrum(sig.x, residual, sig.sample_time),
            "lag_drive": localise.lag(sig.x, residual, sig.sample_time),
            "lag_prediction_rate": localise.lag(ydot, residual, sig.sample_time),
            "flag_threshold": flag,
        }

    def sim_parameters(self) -> AxisParameters:
        """Stage parameters: re-calibrated nominal values plus the accepted effects, fitted."""
        return self.final_.params_

    def summary(self) -> dict:
        """The report.json content (see the README for every field)."""
        ho = self.holdout_
        t = self.signals_.t
        out = {
            "mismatch": bool(self.effects_),
            "verdict": self.verdict_,
            "effects": self.effects_,
            "candidates": sorted(
                ({"name": name, "score": tr.score, "accepted": tr.reason == "accepted", "reason": tr.reason,
                  "p_value": tr.p_value, "nrmse_before": tr.nrmse_before, "nrmse_after": tr.nrmse_after,
                  "delta_bic": tr.delta_bic,
                  "params": tr.candidate.report_params({**tr.fit.params_.__dict__}) if tr.fit else {}}
                 for name, tr in self.trials_.items()), key=lambda c: -c["score"]),
            "segments": [{k: s[k] for k in ("t_start", "t_end", "phase", "residual_rms", "flagged")}
                         for s in self.localisation_["segments"]],
            "holdout": {"t_start": float(t[ho.start]), "t_end": float(t[-1])},
            "noise_rms": self.noise_rms_,
            "nominal": {"params": self.nominal_.values_, "params_std": self.nominal_.std_,
                        "nrmse_holdout": self._holdout_nrmse(self.nominal_.prediction_)},
            "final": {"nrmse_holdout": self._holdout_nrmse(self.final_.prediction_),
                      "residual_rms_over_noise": self.residual_ratio_, "ljung_box_p": self.ljung_box_p_},
            "elapsed_s": self.elapsed_s_,
        }
        if self.signals_.y_sim is not None:
            out["sim_as_given"] = {"nrmse_holdout": nrmse(self.y_[ho], self.signals_.y_sim[ho]),
                                   "nrmse_all": nrmse(self.y_, self.signals_.y_sim)}
        return out
