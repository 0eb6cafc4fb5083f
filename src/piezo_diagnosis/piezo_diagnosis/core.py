# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Locate, name, fit, prove: the mismatch diagnosis as one estimator (``fit()`` returns self).

1. Nominal: with a simulation, the simulation itself (gain and offset calibrated on the
   training part; a surrogate MPI of the simulator carries drive-side effects). Without
   one, the free-weight MPI identified on the training part. A plain play-operator fit is
   the baseline every verdict must beat.
2. The hysteresis model as named physics: a free-weight MPI fitted to the recording
   against the simulation (or a richer MPI against the nominal one). If it predicts the
   held-out part significantly better, the loop shape itself is the mismatch; it is
   reported as such and becomes the nominal for what follows.
3. Localise the residual (phases of the drive, amplitude and rate bins, spectrum,
   coherence with the drive, lag).
4. Forward selection: each candidate effect is fitted on the training part together with
   the nominal's own directions (a weighted linear profile: its weights or its calibration
   re-fitted alongside), and accepted only if, on the held-out part no fit has seen, the
   error drops significantly (against the sensor noise) and clearly, the training BIC
   agrees, and its parameters are not at a bound. Candidates the held-out data cannot tell
   from the winner are reported as equivalent, with the drive that would separate them.
   Repeat on the new residual; stop when nothing passes. Effects are reported only if the
   final model also beats the plain play fit.
"""
from __future__ import annotations

import dataclasses
import math
import multiprocessing
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from piezo_hysteresis.metrics import nrmse_centred

from . import localise
from .candidates import BY_NAME, CANDIDATES, KEYS, Candidate, Context, separating_drive
from piezo_hysteresis.identification.recording_fit import drive_start
from .nominal import MPINominal, SimNominal, StageNominal, plain_play_baseline
from .signals import Signals
from .statistics import improvement_p_value, improvement_p_value_blocks, ljung_box_p, noise_floor

HUBER_K = 1.345
#: What would decide an unconfirmed candidate (see ``Diagnosis._unconfirmed``).
UNCONFIRMED_DRIVE = ("a recording whose held-out part has what its training part had (steps, a second frequency, "
                     "other amplitudes), or a longer record: the training part supports this effect, the held-out "
                     "drive cannot tell it from the hysteresis loop")
#: Singular values of the nominal's (column-normalised) directions below this fraction of the
#: largest are not re-fitted by the profile.
PROFILE_RCOND = 1e-6
#: Backfitting a candidate and the nominal (``Diagnosis._backfit``): at most this many
#: identifications, stopped when no parameter moves by more than the tolerance (in its search
#: scale: a relative change for the log-scaled ones).
BACKFIT_ITERATIONS = 3
BACKFIT_TOLERANCE = 0.02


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
    equivalence_p: float = 0.05         # the winner is not significantly better than another: equivalent
    block_alpha: float = 1.0            # consistency over ten held-out blocks (1: reported, not required)


@dataclass
class Backfit:
    """A candidate with the nominal identified again beside it (``Diagnosis._backfit``)."""

    nominal: object                           # N', identified on E_theta[x] or on y - s_theta
    inside: bool                              # the effect is a drive transform inside N'
    others: dict                              # the free accepted effects' values re-fitted on N'


@dataclass
class Trial:
    candidate: Candidate
    values: dict = field(default_factory=dict)
    prediction: np.ndarray | None = None      # whole recording
    sse_train: float = float("nan")
    nrmse_before: float = float("nan")
    nrmse_after: float = float("nan")
    p_value: float = 1.0
    block_p: float = 1.0
    delta_bic: float = float("nan")
    train_score: float = 0.0                  # relative fall of the training NRMSE (fitted rows)
    at_bound: str = ""                        # a parameter at its bound (not physical), or ""
    passed: bool = False
    reason: str = ""
    chosen_by: str = ""                       # accepted: what decided it among the round's passing ones
    unconfirmable: str = ""                   # the held-out part lacks the phase that shows the effect, or ""
    backfit: "Backfit | None" = None          # the nominal identified again beside this candidate, or None

    @property
    def inside_nominal(self) -> bool:
        """A drive transform folded into the nominal by its backfit (no signature of its own)."""
        return self.backfit is not None and self.backfit.inside

    @property
    def score(self) -> float:
        """Relative fall of the held-out NRMSE (0.3 = 30 % lower)."""
        if not (self.nrmse_before > 0 and math.isfinite(self.nrmse_after)):
            return 0.0
        return 1.0 - self.nrmse_after / self.nrmse_before


class Profile:
    """Weighted least squares of the training residual against the nominal's own directions.

    A candidate's signature s is judged by ``min_d || W (r - s - J d) ||``: what it explains
    beyond moving the nominal's parameters (its weights, or its gain and offset), with Huber
    weights W from the nominal's residual so that a few samples the nominal cannot describe
    (the ringing after a drive switched on abruptly) weigh like the rest.
    """

    def __init__(self, residual: np.ndarray, jacobian: np.ndarray, weights: np.ndarray, rows: slice = slice(None)):
        self.n = residual.shape[0]             # the length a signature must have
        self.rows = rows                       # the samples fitted (the driven part of the training part)
        self.r = residual[rows]
        self.sw = np.sqrt(weights[rows])
        jacobian = jacobian[rows]
        a = jacobian * self.sw[:, None]
        # Directions the training data hardly determine (near-collinear columns) are dropped, so
        # the re-fit cannot swing along them and extrapolate wildly into the held-out part.
        a = a / np.maximum(np.linalg.norm(a, axis=0), 1e-300)
        u, sv, vt = np.linalg.svd(a, full_matrices=False)
        keep = sv > PROFILE_RCOND * max(float(sv[0]) if sv.size else 0.0, 1e-300)
        self.q = u[:, keep]
        self._pinv = (vt[keep].T / sv[keep]) @ u[:, keep].T
        self._col_scale = np.maximum(np.linalg.norm(jacobian * self.sw[:, None], axis=0), 1e-300)

    def residual(self, signature: np.ndarray) -> np.ndarray:
        e = self.sw * (self.r - signature[self.rows])
        return e - self.q @ (self.q.T @ e)

    def coefficients(self, signature: np.ndarray) -> np.ndarray:
        return (self._pinv @ (self.sw * (self.r - signature[self.rows]))) / self._col_scale


_ACTIVE: "Diagnosis | None" = None      # the diagnosis a forked worker runs trials for


def _trial_in_worker(job):
    name, fixed = job
    tr = _ACTIVE._trial(BY_NAME[name], fixed)
    return name, dataclasses.replace(tr, candidate=None)


class Diagnosis:
    """Mismatch diagnosis of a recording against a simulation (or against the recording's own MPI).

    Fitted attributes (scikit-learn style): ``nominal_`` (the model the effects are judged
    against), ``hysteresis_model_`` (dict or None), ``effects_`` (list of dict), ``trials_``
    (last Trial per candidate), ``noise_rms_``, ``phases_``, ``localisation_``,
    ``holdout_`` (slice), ``verdict_``, ``final_prediction_``, ``plain_prediction_``,
    ``unconfirmed_`` (list of dict: possible, not confirmed).
    """

    def __init__(self, config: DiagnosisConfig = DiagnosisConfig(), progress=None, jobs: int = 1):
        self.config = config
        self.progress = progress or (lambda msg: None)
        self.jobs = max(1, int(jobs))

    # ------------------------------------------------------------------ helpers
    def _holdout_nrmse(self, prediction: np.ndarray) -> float:
        return nrmse_centred(self.y_[self.holdout_], prediction[self.holdout_])

    def _train_score(self, before: np.ndarray, after: np.ndarray) -> float:
        """Relative fall of the NRMSE on the fitted training rows."""
        rows = self.profile_.rows
        b = nrmse_centred(self.y_[rows], before[rows])
        return 1.0 - nrmse_centred(self.y_[rows], after[rows]) / b if b > 0 else 0.0

    def _compare(self, before: np.ndarray, after: np.ndarray, sse_before: float, sse_after: float,
                 extra_params: int) -> tuple[float, float, float, float]:
        """Held-out NRMSE before and after, the p-value of the improvement, the BIC change."""
        ho = self.holdout_
        n = self.n_train_
        bic = lambda sse, k: n * math.log(max(sse, 1e-300) / n) + k * math.log(n)   # noqa: E731
        # Two tests: against the sensor noise (powerful when the residual is noise; must reach
        # alpha) and a t-test over ten blocks of the held-out part (honest when the residual is
        # structured: a candidate that merely bends towards the nominal's own error improves
        # some blocks and worsens others; must reach block_alpha). The reported p-value is the
        # first; a failed block test is a reason of its own.
        self._last_block_p = improvement_p_value_blocks(self.y_[ho], before[ho], after[ho])
        p = improvement_p_value(self.y_[ho], before[ho], after[ho], self.noise_rms_)
        return (self._holdout_nrmse(before), self._holdout_nrmse(after), p,
                bic(sse_after, extra_params) - bic(sse_before, 0))

    def _decide(self, tr: Trial, at_bound: str = "") -> Trial:
        cfg = self.config
        if at_bound:
            tr.reason = f"not physical: {at_bound}"
        elif tr.p_value >= cfg.alpha:
            tr.reason = f"held-out error does not fall significantly (p = {tr.p_value:.2g} >= {cfg.alpha:g})"
        elif tr.block_p >= cfg.block_alpha:
            tr.reason = (f"the held-out improvement is not consistent over the held-out part (block test p = "
                         f"{tr.block_p:.2g} >= {cfg.block_alpha:g})")
        elif tr.score < cfg.min_improvement:
            tr.reason = f"held-out NRMSE falls by only {100 * tr.score:.2f} % (< {100 * cfg.min_improvement:g} %)"
        elif tr.delta_bic > -cfg.bic_margin:
            tr.reason = f"the information criterion disagrees (training BIC change {tr.delta_bic:+.1f})"
        elif tr.unconfirmable:
            tr.reason = f"not confirmed: {tr.unconfirmable}"
        else:
            tr.passed = True
        return tr

    def _phase_evidence(self, cand: Candidate, values: dict, before: np.ndarray, after: np.ndarray) -> str:
        """Why the held-out part cannot confirm ``cand``, or "" when it can.

        Some effects have a signature of their own only in one phase of the drive: creep is the
        output moving on while the drive rests. Elsewhere they act like another effect (a
        first-order element under a drive that never rests is a lag at the drive frequency),
        so a held-out improvement counts for them only if the held-out part has that phase for
        long enough (the effect's own time scale) and the improvement is significant there.
        """
        if cand.evidence is None:
            return ""
        phase, seconds = cand.evidence(values, self.context_)
        ho = self.holdout_
        where = np.flatnonzero(self.phases_[ho] == phase) + ho.start
        have = where.size * self.sample_time_
        if have < seconds:
            return (f"it shows while the drive is in {phase}s, and the held-out part has {have:.3g} s of them, "
                    f"less than its time scale ({seconds:.3g} s); elsewhere it acts like a lag")
        p = improvement_p_value(self.y_[where], before[where], after[where], self.noise_rms_)
        if p >= self.config.alpha:
            return (f"its held-out improvement is not in the {phase}s, where it shows (p = {p:.2g} >= "
                    f"{self.config.alpha:g} there); elsewhere it acts like a lag")
        return ""

    def _trials(self, pool: list[Candidate], fixed: list[Trial]) -> list[Trial]:
        """Every candidate of the round; on ``jobs`` forked processes (each trial is independent)."""
        global _ACTIVE
        fixed_spec = [(t.candidate.name, t.values) for t in fixed]
        if self.jobs == 1 or len(pool) == 1 or "fork" not in multiprocessing.get_all_start_methods():
            out = []
            for cand in pool:
                self.progress(f"trying {cand.name}")
                out.append(self._trial(cand, fixed_spec))
            return out
        _ACTIVE = self
        try:
            with multiprocessing.get_context("fork").Pool(self.jobs) as workers:
                done = {}
                for name, tr in workers.imap_unordered(_trial_in_worker, [(c.name, fixed_spec) for c in pool]):
                    self.progress(f"tried {name}")
                    done[name] = dataclasses.replace(tr, candidate=BY_NAME[name])
        finally:
            _ACTIVE = None
        return [done[c.name] for c in pool]

    def _signature(self, name: str, values: dict, n: int) -> np.ndarray:
        return BY_NAME[name].signature(self.nominal_, values, self.context_, n)

    def _fit_values(self, cands: list[Candidate], starts: list[dict], fixed_train: np.ndarray,
                    profile: "Profile | None" = None):
        """Least squares of the profile residual over the candidates' parameters (jointly): the
        training part's profile unless another (``fixed_train`` has its length).
        """
        profile = profile or self.profile_
        params = [(c, p) for c in cands for p in c.params(self.context_)]
        lo = np.array([p.to_z(p.lower) for _, p in params])
        hi = np.array([p.to_z(p.upper) for _, p in params])
        n = fixed_train.shape[0]

        def values_of(z):
            out = {c.name: {} for c in cands}
            for (c, p), zi in zip(params, z):
                out[c.name][p.key] = p.from_z(zi)
            return out

        def residual(z):
            vals = values_of(z)
            s = fixed_train.copy()
            for c in cands:
                s += c.signature(self.nominal_, vals[c.name], self.context_, n)
            return profile.residual(s)

        best = None
        for start in starts:
            z0 = np.array([p.to_z(min(max(start[c.name][p.key], p.lower), p.upper)) for c, p in params])
            z0 = np.clip(z0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
            try:
                sol = least_squares(residual, z0, bounds=(lo, hi), method="trf", diff_step=1e-3, max_nfev=60)
            except (ValueError, FloatingPointError):
                continue
            if best is None or sol.cost < best.cost:
                best = sol
        if best is None:
            return None, None, None
        at_bound = ""
        tol = self.config.bound_tolerance * (hi - lo)
        for (c, p), zi, a, b, t in zip(params, best.x, lo, hi, tol):
            if zi <= a + t or zi >= b - t:
                at_bound = f"{c.name} {p.key} = {p.from_z(zi):.4g} is at its bound [{p.lower:.4g}, {p.upper:.4g}]"
        return values_of(best.x), 2.0 * float(best.cost), at_bound

    def _predict(self, effects: list[tuple[str, dict]]) -> tuple[np.ndarray, np.ndarray]:
        """Whole-recording prediction of the nominal with ``effects`` and its re-fitted own
        directions; and the training signature.
        """
        n, total = self.y_.shape[0], self.n_train_
        s_full = np.zeros(n)
        for name, values in effects:
            s_full += self._signature(name, values, n)
        d = self.profile_.coefficients(s_full[:total])
        return self.nominal_.prediction + s_full + self.jacobian_full_ @ d, s_full[:total]

    def _model(self, effects: list[tuple[str, dict]]) -> tuple[np.ndarray, float]:
        """The nominal with ``effects`` (held at their values): whole-recording prediction and training profile SSE."""
        prediction, fixed_train = self._predict(effects)
        e = self.profile_.residual(fixed_train)
        return prediction, float(e @ e)

    def _trial(self, cand: Candidate, fixed_spec: list, base: tuple[np.ndarray, float] | None = None) -> Trial:
        """``cand`` fitted on top of the ``fixed_spec`` effects and judged against ``base``
        (prediction, training SSE): the current model's unless given.
        """
        before, sse_before = (self.current_prediction_, self.current_sse_) if base is None else base
        reason = cand.unavailable(self.context_)
        if reason:
            return Trial(cand, reason=f"not applicable: {reason}")
        fixed_train = np.zeros(self.n_train_)
        for name, values in fixed_spec:
            fixed_train += self._signature(name, values, self.n_train_)
        try:
            values, sse, at_bound = self._fit_values([cand], [{cand.name: s} for s in cand.starts(self.context_)],
                                                     fixed_train)
        except ValueError as exc:
            return Trial(cand, reason=f"fit failed: {exc}")
        if values is None:
            return Trial(cand, reason="fit failed from every start")
        prediction, sig = self._predict([*fixed_spec, (cand.name, values[cand.name])])
        tr = Trial(cand, values[cand.name], prediction, sse)
        k = len(cand.params(self.context_))
        tr.nrmse_before, tr.nrmse_after, tr.p_value, tr.delta_bic = self._compare(
            before, prediction, sse_before, sse, k)
        tr.block_p = self._last_block_p
        tr.train_score = self._train_score(before, prediction)
        tr.at_bound = at_bound
        tr.unconfirmable = self._phase_evidence(cand, tr.values, before, prediction)
        return self._decide(tr, at_bound)

    # ------------------------------------------------------------------ nominal
    def _nominal(self, sig: Signals):
        """The nominal model, chosen by held-out error among those that may stand for the
        stage, and the hysteresis-model finding if a model fitted to the recording beats the
        simulation (or the paper's 11/11 MPI) significantly.
        """
        train = self.train_
        self.progress("fitting the nominal candidates: free-weight MPI, the project's stage model"
                      + (", the simulation" if sig.y_sim is not None else ", a richer MPI"))
        options = {"mpi": MPINominal.fit(sig.x, sig.y, train, sig.sample_time)}
        try:
            options["stage"] = StageNominal.fit(sig.x, sig.y, train, sig.sample_time)
        except (ValueError, RuntimeError) as exc:            # a recording the stage family cannot fit at all
            self.progress(f"stage model not fitted: {exc}")
        if sig.y_sim is not None:
            options["sim"] = SimNominal.fit(sig.x, sig.y, sig.y_sim, train, sig.sample_time)
            self.sim_as_given_ = self._holdout_nrmse(sig.y_sim)
        else:
            options["mpi21"] = MPINominal.fit(sig.x, sig.y, train, sig.sample_time, n_play=21, n_superposition=21,
                                              n_eigenvalues=options["mpi"].weights.structure.n_eigenvalues)
        self.nominal_options_ = {k: {"name": o.name, "nrmse_holdout": self._holdout_nrmse(o.prediction)}
                                 for k, o in options.items()}
        # The best free-weight MPI of the recording, for the weights file (the compensator's initial_weights).
        mpis = [k for k in ("mpi21", "mpi") if k in options]
        self.mpi_key_ = min(mpis, key=lambda k: self.nominal_options_[k]["nrmse_holdout"])
        self.mpi_nominal_ = options[self.mpi_key_]
        best = min(options, key=lambda k: self.nominal_options_[k]["nrmse_holdout"])
        reference = "sim" if sig.y_sim is not None else "mpi"
        base, challenger = options[reference], options[best]
        r_base = sig.y[train] - base.prediction[train]
        r_ch = sig.y[train] - challenger.prediction[train]
        self.noise_rms_ = noise_floor(sig.y[train] - options["mpi"].prediction[train])
        extra = max(1, challenger.jacobian(slice(0, 2)).shape[1] - base.jacobian(slice(0, 2)).shape[1])
        before, after, p, dbic = self._compare(base.prediction, challenger.prediction, float(r_base @ r_base),
                                               float(r_ch @ r_ch), extra)
        tr = Trial(Candidate("hysteresis_model", "model", lambda c: [], lambda c: [], None), {}, challenger.prediction,
                   nrmse_before=before, nrmse_after=after, p_value=p, block_p=self._last_block_p, delta_bic=dbic)
        if best == reference:
            name = base.name.split(" (")[0]
            tr.reason = f"{name if name.startswith('the ') else 'the ' + name} predicts the held-out part best"
            self.hysteresis_trial_ = tr
            return base, None
        self._decide(tr)
        self.hysteresis_trial_ = tr
        if not tr.passed:
            return base, None
        if best == "stage":
            # The same family with other parameters: re-calibration, not missing physics.
            tr.reason = "accepted: the stage model re-calibrated on the recording (parameter mismatch, not physics)"
            return challenger, None
        label = ("the simulation's hysteresis (or creep) differs from the recording's: a free-weight MPI identified "
                 "on the recording predicts it better" if reference == "sim" else
                 "the loop shape needs more operators than the paper's 11/11: an MPI with 21 play and 21 "
                 "superposition operators predicts it better")
        finding = {"name": "hysteresis_model", "explanation": label, "nrmse_before": before, "nrmse_after": after,
                   "p_value": p, "nominal_before": base.name, "nominal_after": challenger.name}
        return challenger, finding

    def _use_nominal(self, nominal) -> None:
        """Judge the candidates against ``nominal`` from now on: its Huber weights, Jacobian and
        training profile, and the current model = the nominal re-fitted in its own directions.
        """
        sig = self.signals_
        n_train = self.n_train_
        self.nominal_ = nominal
        nominal.coupled = sig.y_other
        residual = sig.y - nominal.prediction
        r_train = residual[:n_train]
        lead = min(drive_start(sig.x), n_train - 1000)
        fitted = r_train[lead:]
        # The Huber weights of the nominal's own refinement, so that with no effect the profile
        # re-fit moves the nominal by (almost) nothing.
        sigma = 1.4826 * float(np.median(np.abs(fitted - np.median(fitted)))) or 1.0
        self.huber_ = np.minimum(1.0, HUBER_K * sigma / np.maximum(np.abs(residual), 1e-300))   # whole recording
        self.jacobian_full_ = nominal.jacobian()
        self.profile_ = Profile(r_train, self.jacobian_full_[:n_train], self.huber_[:n_train],
                                slice(lead, n_train))
        d0 = self.profile_.coefficients(np.zeros(n_train))
        e0 = self.profile_.residual(np.zeros(n_train))
        self.current_prediction_, self.current_sse_ = nominal.prediction + self.jacobian_full_ @ d0, float(e0 @ e0)

    # ------------------------------------------------------------------ fit
    def fit(self, sig: Signals, axis: str = "x") -> "Diagnosis":
        cfg = self.config
        t0 = time.perf_counter()
        self.signals_ = sig
        self.y_ = sig.y
        self.sample_time_ = sig.sample_time
        n = sig.y.shape[0]
        n_train = int(round(cfg.train_fraction * n))
        self.n_train_ = n_train
        self.train_, self.holdout_ = slice(0, n_train), slice(n_train, n)
        self.sim_as_given_ = None
        self.progress("nominal model: " + ("the simulation, and a free-weight MPI of the recording" if sig.y_sim is not
                                           None else "a free-weight MPI identified on the training part"))
        self.nominal_, self.hysteresis_model_ = self._nominal(sig)
        self.plain_prediction_ = plain_play_baseline(sig.x, sig.y, self.train_)
        self.noise_rms_ = noise_floor(sig.y[self.train_] - self.nominal_.prediction[self.train_])
        self._use_nominal(self.nominal_)
        self.nominal_refit_ = self.current_prediction_
        self.nominal_name_ = self.nominal_.name
        e0 = self.profile_.residual(np.zeros(n_train))
        if sig.others and len(sig.others) > 1:
            sig = self.signals_ = self._choose_coupling_axis(sig, e0)
            self.nominal_.coupled = sig.y_other

        y0 = self.nominal_.prediction
        dx = np.abs(np.diff(sig.x, prepend=sig.x[:1])) / sig.sample_time
        self.phases_ = localise.drive_phases(sig.x, sig.sample_time)
        self.context_ = Context(
            sample_time=sig.sample_time, duration=float(n * sig.sample_time),
            max_rate=float(np.quantile(dx[self.phases_ != "step"], 0.999)) or 1.0,
            y_span=float(np.ptp(sig.y)), y_min=float(np.min(y0)), y_max=float(np.max(y0)),  # (the first nominal's)
            coupling_axis=sig.coupling_axis)
        self.localisation_ = self._localise(sig.y - y0, dx)

        accepted: list[Trial] = []
        self.trials_: dict[str, Trial] = {}
        self.effects_: list[dict] = []
        pool = list(CANDIDATES)
        for round_no in range(cfg.max_effects):
            self.progress(f"round {round_no + 1}: {len(pool)} candidates")
            trials = self._trials(pool, self._free(accepted))
            for tr in trials:
                self.trials_[tr.candidate.name] = tr
            passing = [tr for tr in trials if tr.passed]
            if not passing:
                break
            if hasattr(self.nominal_, "through"):
                # (in this process: forked workers ran these identifications 2-5 x slower)
                for tr in passing:
                    self._backfit(tr, accepted)
            best, equivalent = self._choose(passing)
            for tr in passing:
                if tr is not best:
                    tr.reason = ("as good as " + best.candidate.name + " on the held-out data (equivalent)"
                                 if tr in equivalent else
                                 f"passes, but explains less than {best.candidate.name}; tried again next round")
            best.reason = "accepted"
            if best.backfit is not None:
                self._commit_backfit(best, accepted)
                accepted.append(best)
            else:
                accepted.append(best)
                if len(self._free(accepted)) > 1:
                    self._refit_jointly(accepted)
                self.current_prediction_, self.current_sse_ = best.prediction, best.sse_train
            self.effects_.append(self._effect_entry(best, equivalent))
            pool = [tr.candidate for tr in trials if tr is not best and tr.prediction is not None and tr.p_value < 0.05
                    and tr not in equivalent]
            if not pool:
                break
        self.accepted_ = accepted
        self.final_prediction_ = self.current_prediction_
        self._estimate_on_whole_recording()
        self.unconfirmed_ = self._unconfirmed()
        self._mark_stand_ins()
        self._conclude()
        self.elapsed_s_ = time.perf_counter() - t0
        return self

    def _unconfirmed(self) -> list[dict]:
        """Candidates the training part supports as strongly as an accepted effect must (its
        NRMSE falls by the margin, the BIC agrees, no parameter at a bound) while the held-out
        part neither confirms nor refutes them (its NRMSE moves by less than the margin).

        Typical of a drive whose only informative event lies in the training part: under a
        steady one-tone sine a lag (delay, low-pass, resonance) is a wider loop, and only the
        switch-on transient tells them apart. They are reported as possible, never as found,
        strongest training evidence first, with the drive that would decide.
        """
        cfg = self.config
        taken = {tr.candidate.name for tr in self.accepted_}
        out = []
        for name, tr in self.trials_.items():
            if name in taken or tr.passed or tr.prediction is None or tr.at_bound:
                continue                 # (no prediction: not applicable, or the fit failed)
            if tr.train_score >= cfg.min_improvement and tr.delta_bic <= -cfg.bic_margin \
                    and (abs(tr.score) < cfg.min_improvement or (tr.unconfirmable and tr.score > 0)):
                out.append(tr)
        out.sort(key=lambda tr: tr.delta_bic)
        return [{"name": tr.candidate.name, "params": self._report_params(tr.candidate.name, tr.values),
                 "train_nrmse_fall": tr.train_score, "delta_bic": tr.delta_bic, "heldout_nrmse_fall": tr.score,
                 "deciding_drive": (f"a held-out part where the drive rests after moves ({tr.unconfirmable})"
                                    if tr.unconfirmable else UNCONFIRMED_DRIVE)} for tr in out]

    def _mark_stand_ins(self) -> None:
        """An accepted effect that no longer passes on top of the strongest unconfirmed
        candidate explains what that candidate explains: the held-out part confirms the
        effect, the training part prefers the candidate, and this drive cannot tell them
        apart. The candidate is added to the effect's equivalents (``unconfirmed``: true),
        with the drive that would separate them; the effect stays reported.

        (Moving such effects to the unconfirmed ones instead was tried on the semi-real study:
        it removed one false alarm and one right name, the same situation both times.)
        """
        if not (self.accepted_ and self.unconfirmed_):
            return
        top = self.trials_[self.unconfirmed_[0]["name"]]
        free = self._free(self.accepted_)
        for tr, entry in zip(self.accepted_, self.effects_):
            if tr.inside_nominal:
                continue             # (folded into the nominal: it has no signature to test again)
            fixed = [(top.candidate.name, top.values),
                     *((a.candidate.name, a.values) for a in free if a is not tr)]
            again = self._trial(tr.candidate, fixed, base=self._model(fixed))
            if again.passed:
                continue
            entry["equivalent"].append({
                "name": top.candidate.name, "params": self._report_params(top.candidate.name, top.values),
                "nrmse_after": top.nrmse_after, "unconfirmed": True,
                "heldout_nrmse_fall_on_top": again.score,
                "separating_drive": separating_drive(tr.candidate.name, top.candidate.name)})

    def _choose_coupling_axis(self, sig: Signals, e0: np.ndarray) -> Signals:
        """The other axis whose output explains most of the training residual beyond the
        nominal's own directions (a gain on it, as the cross_coupling candidate fits); that
        candidate is then judged on it like any other.
        """
        def explained(y_other: np.ndarray) -> float:
            s = y_other[:self.n_train_] - np.mean(y_other[:self.n_train_])
            q = e0 - self.profile_.residual(s)          # the whitened, projected signature
            qq = float(q @ q)
            return float(q @ e0) ** 2 / qq if qq > 0 else 0.0
        scores = {a: explained(y) for a, y in sig.others.items()}
        best = max(scores, key=scores.get)
        self.coupling_screen_ = scores
        self.progress("coupling axis: " + ", ".join(f"{a} explains {v:.3g}" for a, v in scores.items())
                      + f"; cross_coupling is tried on {best}")
        return dataclasses.replace(sig, y_other=sig.others[best], coupling_axis=best)

    def _choose(self, passing: list[Trial]) -> tuple[Trial, list[Trial]]:
        """The round's effect and the passing candidates equivalent to it.

        The held-out part ranks the candidates; those it cannot tell from the best are
        equivalent (``_equivalents``), and among that group the simplest is named: fewest
        parameters (a delay's one against a resonance's two), then the training BIC. A held-out
        tie is no evidence for the richer model, and the training BIC alone is not enough
        either: against a residual the nominal leaves structured it is overconfident (the own
        family's case 0, a 6.7 x noise delay: a resonance 11 lower in BIC, held-out equal to
        four digits).
        """
        top = max(passing, key=lambda tr: tr.score)
        group = [top, *self._equivalents(top, passing)]
        best = min(group, key=lambda tr: (len(tr.candidate.params(self.context_)), tr.delta_bic))
        best.chosen_by = "held-out error" if best is top else (
            f"fewest parameters, then the training BIC, among candidates the held-out part cannot tell apart "
            f"({top.candidate.name} held-out {top.nrmse_after:.4g}, this {best.nrmse_after:.4g})")
        return best, [tr for tr in group if tr is not best]

    def _equivalents(self, best: Trial, passing: list[Trial]) -> list[Trial]:
        """Passing candidates the winner does not beat on the held-out part: not significantly
        (p >= equivalence_p), or by less than the margin an accepted effect must gain
        (min_improvement): against a structured residual the noise-based test calls a 0.2 %
        difference significant, and a margin too small to accept an effect is too small to
        prefer one.
        """
        ho = self.holdout_
        out = []
        for tr in passing:
            if tr is best:
                continue
            p = improvement_p_value(self.y_[ho], tr.prediction[ho], best.prediction[ho], self.noise_rms_)
            closer = 1.0 - best.nrmse_after / tr.nrmse_after < self.config.min_improvement
            if p >= self.config.equivalence_p or closer:
                out.append(tr)
        return out

    def _fit_jointly(self, accepted: list[Trial], profile: Profile):
        """The accepted effects' parameters fitted together on ``profile``'s rows, from their current values."""
        start = {tr.candidate.name: tr.values for tr in accepted}
        return self._fit_values([tr.candidate for tr in accepted], [start],
                                np.zeros(profile.n), profile=profile)

    def _free(self, accepted: list[Trial]) -> list[Trial]:
        """The accepted effects that act as signatures on the nominal (not folded into it)."""
        return [tr for tr in accepted if not tr.inside_nominal]

    def _refit_jointly(self, accepted: list[Trial]) -> None:
        """Screening held the earlier effects at the values of their round: refit all together
        (those folded into the nominal are in it already).
        """
        self.progress("refitting the accepted effects together")
        free = self._free(accepted)
        values, sse, at_bound = self._fit_jointly(free, self.profile_)
        if values is None or at_bound or sse >= free[-1].sse_train:
            return          # (a joint fit that pushes a parameter to its bound keeps the rounds' values)
        prediction, _ = self._predict([(tr.candidate.name, values[tr.candidate.name]) for tr in free])
        for tr in free:
            tr.values = values[tr.candidate.name]
        free[-1].prediction, free[-1].sse_train = prediction, sse
        for entry, tr in zip(self.effects_, accepted):
            if tr in free:
                entry["params"] = self._report_params(tr.candidate.name, tr.values)

    def _backfit(self, tr: Trial, accepted: list[Trial]) -> None:
        """Identify the nominal again together with a passing candidate (backfitting).

        A nominal identified on the recording has already bent its weights part of the way
        towards what the recording has and it lacks (a free-weight MPI widens its loop and
        shifts its creep, even takes another number of creep eigenvalues, to mimic a lag), so
        the linearised profile under-estimates an effect (a 1-sample delay fitted at 0.84) and
        leaves the nominal's distortion for later rounds to "explain" with effects that are not
        there. Here the nominal is identified again (its creep eigenvalues selected again) with
        the candidate in place, and the candidate re-fitted on that nominal's profile (with the
        accepted effects that stay signatures), until its parameters move by less than
        BACKFIT_TOLERANCE:

        - a drive-side effect that transforms the drive goes *inside* the nominal: N' is
          identified on E_theta[x] (the other effects' signatures taken off the output);
        - every other candidate is backfitted: N' is identified on y - s_theta(N) (its own and
          the other effects' signatures on the current nominal taken off the output), and stays
          a signature on N'.

        Every passing candidate of a round gets the same treatment, so none wins the round by
        it alone. The trial then carries this model (``tr.backfit``) and is judged again on the
        held-out part against the model before the round; it stays the profile's if an
        identification fails, a parameter ends at its bound, or it no longer passes.
        """
        cand, ctx, sig = tr.candidate, self.context_, self.signals_
        inside_drive = cand.drive is not None
        base, x0 = self.nominal_, self.nominal_.x
        free = self._free(accepted)
        n = self.y_.shape[0]
        if inside_drive:
            # theta's signature on N_k = N(E_theta_k[x0]): N_k(E_theta[x0]) - N_k(E_theta_k[x0])
            fitted_cand = dataclasses.replace(cand, signature=lambda nom, v, c, m: nom.surrogate_difference(
                cand.drive(v, c, x0[:m]), m))
        else:
            fitted_cand = cand
        cands = [fitted_cand, *(o.candidate for o in free)]
        kept = (self.nominal_, self.huber_, self.jacobian_full_, self.profile_, self.current_prediction_,
                self.current_sse_)
        before = self.current_prediction_
        values = {o.candidate.name: o.values for o in free}
        values[cand.name] = tr.values
        nominal, used, eigenvalues = base, None, None     # (selected again on the first identification only)
        label = "identifying the nominal again " + ("with " + cand.name + " in its drive" if inside_drive
                                                    else "beside " + cand.name)
        self.progress(label)
        try:
            for _ in range(BACKFIT_ITERATIONS):
                used = values
                # The output without the signatures that stay outside the nominal, on the current nominal.
                outside = np.zeros(n)
                for c in cands:
                    if c is not fitted_cand or not inside_drive:
                        outside += c.signature(nominal, values[c.name], ctx, n)
                drive = cand.drive(values[cand.name], ctx, x0) if inside_drive else x0
                nominal = base.through(drive, sig.y - outside, self.train_, self.sample_time_,
                                       cand.name if inside_drive else "", n_eigenvalues=eigenvalues)
                if isinstance(nominal, MPINominal):
                    eigenvalues = nominal.weights.structure.n_eigenvalues
                self._use_nominal(nominal)
                values, _, at_bound = self._fit_values(cands, [values], np.zeros(self.n_train_))
                if values is None or at_bound:
                    return
                step = max(abs(p.to_z(values[c.name][p.key]) - p.to_z(used[c.name][p.key]))
                           for c in cands for p in c.params(ctx))
                if step < BACKFIT_TOLERANCE:
                    break
            if inside_drive:
                values[cand.name] = used[cand.name]          # the theta inside N'
            outside_spec = [(c.name, values[c.name]) for c in cands if c is not fitted_cand or not inside_drive]
            prediction, sse = self._model(outside_spec)
        except (ValueError, RuntimeError) as exc:
            self.progress(f"{cand.name}: the nominal could not be identified with it ({exc}); kept as a signature")
            return
        finally:
            (self.nominal_, self.huber_, self.jacobian_full_, self.profile_, self.current_prediction_,
             self.current_sse_) = kept
        nrmse_before, nrmse_after, p, _ = self._compare(before, prediction, 1.0, 1.0, 0)
        if not (p < self.config.alpha and 1.0 - nrmse_after / nrmse_before >= self.config.min_improvement):
            self.progress(f"{cand.name}: with the nominal identified again beside it the held-out error falls by "
                          f"{100 * (1.0 - nrmse_after / nrmse_before):.2f} % (p = {p:.2g}); kept as it was")
            return
        tr.backfit = Backfit(nominal, inside_drive, {o.candidate.name: values[o.candidate.name] for o in free})
        tr.values = values[cand.name]
        tr.prediction, tr.sse_train = prediction, sse
        tr.nrmse_after, tr.p_value, tr.block_p = nrmse_after, p, self._last_block_p

    def _commit_backfit(self, tr: Trial, accepted: list[Trial]) -> None:
        """The accepted ``tr`` with its re-identified nominal (``_backfit``): the candidates are
        judged against N' from now on (with the effect inside it, for a drive transform).
        """
        self._use_nominal(tr.backfit.nominal)
        for entry, other in zip(self.effects_, accepted):
            if other.candidate.name in tr.backfit.others:
                other.values = tr.backfit.others[other.candidate.name]
                entry["params"] = self._report_params(other.candidate.name, other.values)
        self.current_prediction_, self.current_sse_ = tr.prediction, tr.sse_train

    def _estimate_on_whole_recording(self) -> None:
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
        if not self.accepted_:
            return
        n = self.y_.shape[0]
        self.progress("estimating the accepted effects' parameters on the whole recording")
        whole = Profile(self.y_ - self.nominal_.prediction, self.jacobian_full_, self.huber_,
                        slice(self.profile_.rows.start, n))
        free = self._free(self.accepted_)
        values, _, at_bound = self._fit_jointly(free, whole) if free else ({}, 0.0, "")
        kept = "the fit failed" if values is None else at_bound
        for entry, tr in zip(self.effects_, self.accepted_):
            entry["params_training"] = entry["params"]
            if tr.inside_nominal:
                entry["estimated_on"] = "training part, the nominal identified again with it in its drive"
            elif kept:
                entry["estimated_on"] = f"training part (on the whole recording {kept})"
            else:
                entry["params"] = self._report_params(tr.candidate.name, values[tr.candidate.name])
                entry["estimated_on"] = "whole recording"

    def _output_centre(self) -> float:
        """The nominal's output at the centre of the drive range from rest (the sensor offset)."""
        n = self.nominal_
        if isinstance(n, SimNominal):
            inner = n.surrogate
            centre = inner.output_offset if isinstance(inner, StageNominal) else inner.weights.output_offset
            return n.gain * centre + n.offset
        if isinstance(n, StageNominal):
            return n.output_offset
        return float(n.weights.output_offset)

    def _report_params(self, name: str, values: dict) -> dict:
        if name == "saturation":
            # Clipping level, and its distance from the output at the drive's centre (the
            # stage's symmetric saturation_limit).
            level = float(values["limit"])
            return {"limit": abs(level - self._output_centre()), "level": level,
                    "side": "upper" if level > 0.5 * (self.context_.y_min + self.context_.y_max) else "lower"}
        if name == "cross_coupling":
            return {"gain": float(values["gain"]), "axis": self.signals_.coupling_axis}
        return {k: float(values[k]) for k in KEYS[name]}

    def _effect_entry(self, tr: Trial, equivalent: list[Trial]) -> dict:
        name = tr.candidate.name
        return {"name": name, "side": tr.candidate.side, "params": self._report_params(name, tr.values),
                "nrmse_before": tr.nrmse_before, "nrmse_after": tr.nrmse_after, "p_value": tr.p_value,
                "chosen_by": tr.chosen_by, "nominal_identified_again": tr.backfit is not None,
                "inside_nominal": tr.inside_nominal,
                "equivalent": [{"name": e.candidate.name, "params": self._report_params(e.candidate.name, e.values),
                                "nrmse_after": e.nrmse_after,
                                "separating_drive": separating_drive(name, e.candidate.name)}
                               for e in equivalent]}

    def _conclude(self) -> None:
        cfg = self.config
        ho = self.holdout_
        self.plain_nrmse_ = self._holdout_nrmse(self.plain_prediction_)
        final_nrmse = self._holdout_nrmse(self.final_prediction_)
        self.withheld_ = []
        if self.effects_ and not final_nrmse < self.plain_nrmse_:
            # An effect is reported only when the final model beats the plain fit too.
            self.withheld_ = self.effects_
            self.effects_ = []
            self.final_prediction_ = self.nominal_refit_
            final_nrmse = self._holdout_nrmse(self.final_prediction_)
        res = self.y_ - self.final_prediction_
        rms = float(np.sqrt(np.mean(res[ho] ** 2)))
        self.residual_ratio_ = rms / self.noise_rms_ if self.noise_rms_ > 0 else math.inf
        self.ljung_box_p_ = ljung_box_p(res[ho], decimate=max(1, int(round(0.01 / self.sample_time_))))
        structured = self.residual_ratio_ > cfg.structure_ratio
        parts = []
        if self.effects_:
            parts.append("mismatch: " + ", ".join(e["name"] for e in self.effects_))
        if self.hysteresis_model_:
            parts.append("hysteresis model: " + self.hysteresis_model_["explanation"])
        if self.withheld_:
            parts.append("effects not reported (" + ", ".join(e["name"] for e in self.withheld_) + "): the final "
                         f"model does not beat the plain play-operator fit (held-out {final_nrmse:.4g} vs "
                         f"{self.plain_nrmse_:.4g})")
        if not parts:
            parts.append("structured residual that no candidate explains" if structured else "no significant mismatch")
        elif structured:
            parts.append("structure remains that no candidate explains")
        if self.unconfirmed_:
            top = self.unconfirmed_[0]
            params = ", ".join(f"{k} {v:.4g}" for k, v in top["params"].items() if not isinstance(v, str))
            parts.append(f"possible, not confirmed: {top['name']} ({params}) explains the training part "
                         f"({100 * top['train_nrmse_fall']:.1f} % lower) but the held-out part cannot tell it apart"
                         + (f"; likewise {', '.join(u['name'] for u in self.unconfirmed_[1:])}"
                            if len(self.unconfirmed_) > 1 else ""))
        self.verdict_ = "; ".join(parts)

    def _localise(self, residual: np.ndarray, rate: np.ndarray) -> dict:
        sig = self.signals_
        labels = self.phases_
        segs = localise.segments(sig.t, labels, residual)
        flag = 3.0 * self.noise_rms_
        for s in segs:
            s["flagged"] = bool(s["residual_rms"] > flag)
        ydot = np.gradient(self.nominal_.prediction)
        return {
            "segments": segs,
            "by_phase": localise.by_phase(labels, residual),
            "by_amplitude": localise.binned_rms(np.abs(sig.x - np.median(sig.x)), residual),
            "by_rate": localise.binned_rms(rate, residual),
            "spectrum": localise.spectrum(sig.x, residual, sig.sample_time),
            "lag_drive": localise.lag(sig.x, residual, sig.sample_time),
            "lag_prediction_rate": localise.lag(ydot, residual, sig.sample_time),
            "flag_threshold": flag,
        }

    def summary(self) -> dict:
        """The report.json content (see docs/diagnosis.md for every field)."""
        ho = self.holdout_
        t = self.signals_.t
        out = {
            "mismatch": bool(self.effects_),
            "verdict": self.verdict_,
            "effects": self.effects_,
            "hysteresis_model": self.hysteresis_model_,
            "withheld_effects": self.withheld_,
            "unconfirmed": self.unconfirmed_,
            "candidates": sorted(
                ({"name": name, "score": tr.score, "accepted": tr.reason == "accepted", "reason": tr.reason,
                  "p_value": tr.p_value, "block_p": tr.block_p, "nrmse_before": tr.nrmse_before,
                  "nrmse_after": tr.nrmse_after, "delta_bic": tr.delta_bic,
                  "params": self._report_params(name, tr.values) if tr.values else {}}
                 for name, tr in self.trials_.items()), key=lambda c: -c["score"]),
            "segments": [{k: s[k] for k in ("t_start", "t_end", "phase", "residual_rms", "flagged")}
                         for s in self.localisation_["segments"]],
            "holdout": {"t_start": float(t[ho.start]), "t_end": float(t[-1])},
            "metric": "NRMSE about the mean on the held-out part: ||y - y_hat|| / ||y - mean(y)||",
            "noise_rms": self.noise_rms_,
            "nominal": {"name": self.nominal_name_, "nrmse_holdout": self._holdout_nrmse(self.nominal_refit_),
                        "identified_again_through": [tr.candidate.name for tr in self.accepted_ if tr.inside_nominal],
                        "options": self.nominal_options_,
                        "hysteresis_trial": {"nrmse_before": self.hysteresis_trial_.nrmse_before,
                                             "nrmse_after": self.hysteresis_trial_.nrmse_after,
                                             "p_value": self.hysteresis_trial_.p_value,
                                             "decision": self.hysteresis_trial_.reason or "accepted"}},
            "baseline": {"plain_play_nrmse_holdout": self.plain_nrmse_},
            "final": {"nrmse_holdout": self._holdout_nrmse(self.final_prediction_),
                      "residual_rms_over_noise": self.residual_ratio_, "ljung_box_p": self.ljung_box_p_},
            "elapsed_s": self.elapsed_s_,
        }
        if isinstance(self.nominal_, SimNominal):
            out["nominal"]["surrogate_nrmse"] = self.nominal_.surrogate_error
            out["nominal"]["surrogate"] = self.nominal_.surrogate.name
            out["nominal"]["calibration"] = {"gain": self.nominal_.gain, "offset": self.nominal_.offset}
        if self.sim_as_given_ is not None:
            out["sim_as_given"] = {"nrmse_holdout": self.sim_as_given_}
        return out
