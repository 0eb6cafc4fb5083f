# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""One candidate on one recording: fitted on the training part, judged on the held-out part.

:func:`trial` fits a candidate (with the accepted effects held) by least squares of the
profile residual, and returns a :class:`Trial` with its :class:`Evidence`: the held-out
NRMSE before and after, the p-values of the improvement, the training BIC change.
:func:`decide` says whether it passes. Everything is a function of the
:class:`~.state.RecordingState` it is given.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from .candidates import Candidate, by_name
from .config import DiagnosisConfig
from .forked import try_candidates
from .profile import Profile
from .state import HeldOut, RecordingState
from .statistics import improvement_p_value, improvement_p_value_blocks


@dataclass(frozen=True)
class Evidence:
    """What the held-out part (and the training BIC) says about a model against the one before."""

    nrmse_before: float = float("nan")
    nrmse_after: float = float("nan")
    p_value: float = 1.0                      # against the sensor noise
    block_p: float = 1.0                      # consistency over the held-out blocks
    delta_bic: float = float("nan")           # training BIC after - before

    @property
    def score(self) -> float:
        """Relative fall of the held-out NRMSE (0.3 = 30 % lower)."""
        if not (self.nrmse_before > 0 and math.isfinite(self.nrmse_after)):
            return 0.0
        return 1.0 - self.nrmse_after / self.nrmse_before


@dataclass(frozen=True, eq=False)
class Backfit:
    """A candidate with the nominal identified again beside it (``backfit.backfit``)."""

    state: RecordingState                     # judged against N', identified on E_theta[x] or on y - s_theta
    inside: bool                              # the effect is a drive transform inside N'
    others: dict                              # the free accepted effects' values re-fitted on N'


@dataclass(frozen=True, eq=False)
class Trial:
    """A candidate fitted and judged (decisions of the selection are added with ``dataclasses.replace``)."""

    candidate: Candidate
    values: dict = field(default_factory=dict)
    prediction: np.ndarray | None = None      # whole recording
    sse_train: float = float("nan")
    evidence: Evidence = Evidence()
    train_score: float = 0.0                  # relative fall of the training NRMSE (fitted rows)
    at_bound: str = ""                        # a parameter at its bound (not physical), or ""
    unconfirmable: str = ""                   # the held-out part lacks the phase that shows the effect, or ""
    shown: str = ""                           # where the held-out part shows it, for effects that show somewhere
    passed: bool = False
    reason: str = ""
    chosen_by: str = ""                       # accepted: what decided it among the round's passing ones
    backfit: Backfit | None = None            # the nominal identified again beside this candidate, or None

    @property
    def name(self) -> str:
        return self.candidate.name

    @property
    def inside_nominal(self) -> bool:
        """A drive transform folded into the nominal by its backfit (no signature of its own)."""
        return self.backfit is not None and self.backfit.inside

    @property
    def score(self) -> float:
        return self.evidence.score

    @property
    def nrmse_before(self) -> float:
        return self.evidence.nrmse_before

    @property
    def nrmse_after(self) -> float:
        return self.evidence.nrmse_after

    @property
    def p_value(self) -> float:
        return self.evidence.p_value

    @property
    def delta_bic(self) -> float:
        return self.evidence.delta_bic


def compare(heldout: HeldOut, before: np.ndarray, after: np.ndarray, sse_before: float, sse_after: float,
            extra_params: int, config: DiagnosisConfig, before_noise_rms: float = 0.0) -> Evidence:
    """Held-out NRMSE before and after, the p-values of the improvement, the BIC change.

    Two tests: against the sensor noise (powerful when the residual is noise; must reach
    alpha) and a t-test over blocks of the held-out part (honest when the residual is
    structured: a candidate that merely bends towards the nominal's own error improves some
    blocks and worsens others; must reach block_alpha). ``extra_params`` is what ``after``
    has more than ``before`` (the BIC's penalty). ``before_noise_rms``: noise ``before``
    carries of its own and ``after`` does not (a simulation that is a measurement, against a
    model identified on the recording): its share is taken off every measure of ``before``.
    """
    ho = heldout.split.holdout
    n = heldout.split.n_train
    y = heldout.y
    bic = lambda sse, k: n * math.log(max(sse, 1e-300) / n) + k * math.log(n)   # noqa: E731
    own = before_noise_rms ** 2
    nrmse_before = heldout.nrmse(before)
    if own > 0:
        spread = float(np.mean((y[ho] - y[ho].mean()) ** 2))
        nrmse_before = math.sqrt(max(nrmse_before ** 2 - own / spread, 0.0)) if spread > 0 else nrmse_before
    return Evidence(
        nrmse_before=nrmse_before, nrmse_after=heldout.nrmse(after),
        p_value=improvement_p_value(y[ho], before[ho], after[ho], heldout.noise_rms, before_noise_rms),
        block_p=improvement_p_value_blocks(y[ho], before[ho], after[ho], config.holdout_blocks, before_noise_rms),
        delta_bic=bic(sse_after, extra_params) - bic(max(sse_before - n * own, 1e-300), 0))


def decide(tr: Trial, config: DiagnosisConfig) -> Trial:
    """``tr`` passed, or the first reason it does not."""
    ev = tr.evidence
    if tr.at_bound:
        # Searched from a scan of the whole range, a fit that still ends on a bound wants to go
        # beyond it: the effect is another one that it mimics, or lies outside its physical range.
        reason = f"not physical: {tr.at_bound} (the truth may lie outside this range)"
    elif ev.p_value >= config.alpha:
        reason = f"held-out error does not fall significantly (p = {ev.p_value:.2g} >= {config.alpha:g})"
    elif ev.block_p >= config.block_alpha:
        reason = (f"the held-out improvement is not consistent over the held-out part (block test p = "
                  f"{ev.block_p:.2g} >= {config.block_alpha:g})")
    elif ev.score < config.min_improvement:
        reason = f"held-out NRMSE falls by only {100 * ev.score:.2f} % (< {100 * config.min_improvement:g} %)"
    elif ev.delta_bic > -config.bic_margin:
        reason = f"the information criterion disagrees (training BIC change {ev.delta_bic:+.1f})"
    elif tr.unconfirmable:
        reason = f"not confirmed: {tr.unconfirmable}"
    else:
        return dataclasses.replace(tr, passed=True, reason="")
    return dataclasses.replace(tr, passed=False, reason=reason)


def phase_evidence(state: RecordingState, cand: Candidate, values: dict, before: np.ndarray, after: np.ndarray,
                   config: DiagnosisConfig) -> str:
    """Why the held-out part cannot confirm ``cand``, or "" when it can (:func:`where_shown`)."""
    return where_shown(state, cand, values, before, after, config)[0]


def where_shown(state: RecordingState, cand: Candidate, values: dict, before: np.ndarray, after: np.ndarray,
                config: DiagnosisConfig) -> tuple[str, str]:
    """(why the held-out part cannot confirm ``cand`` or "", where it shows it or "").

    Some effects have a signature of their own only in one phase of the drive: creep is the
    output moving on while the drive rests. Elsewhere they act like another effect (a
    first-order element under a drive that never rests is a lag at the drive frequency),
    so a held-out improvement counts for them only if the held-out part has that phase for
    long enough (the effect's own time scale) and the improvement is significant there.

    Others show only in a band of frequencies: a resonance is the stage ringing, or answering
    a drive, near its own frequency; under slower drives a second-order element is a lag too.
    Its improvement must then be significant within the band (:func:`band_evidence`).
    """
    shown = cand.evidence(values, state.context)
    if shown is None:
        return "", ""
    phase, need = shown
    if phase == "band":
        return band_evidence(state, need, before, after, config)
    seconds = need
    ho = state.split.holdout
    where = np.flatnonzero(state.phases[ho] == phase) + ho.start
    have = where.size * state.sample_time
    if have < seconds:
        return (f"it shows while the drive is in {phase}s, and the held-out part has {have:.3g} s of them, "
                f"less than its time scale ({seconds:.3g} s); elsewhere it acts like a lag"), ""
    p = improvement_p_value(state.y[where], before[where], after[where], state.noise_rms)
    if p >= config.alpha:
        return (f"its held-out improvement is not in the {phase}s, where it shows (p = {p:.2g} >= "
                f"{config.alpha:g} there); elsewhere it acts like a lag"), ""
    return "", f"in the held-out {phase}s ({have:.3g} s of them; p = {p:.2g} there)"


def band_evidence(state: RecordingState, band: tuple[float, float], before: np.ndarray, after: np.ndarray,
                  config: DiagnosisConfig) -> tuple[str, str]:
    """(why the held-out part cannot confirm an effect that shows in ``band`` = (lo, hi) [Hz]
    or "", where it shows it or "").

    The held-out recording and both predictions are projected onto the band (its DFT bins;
    an orthogonal projection, so white sensor noise stays white with the same rms there and
    :func:`improvement_p_value` holds as it is), and the improvement must be significant there.
    """
    lo, hi = band
    ho = state.split.holdout
    n = ho.stop - ho.start
    f = np.fft.rfftfreq(n, state.sample_time)
    keep = (f >= lo) & (f <= hi)
    if not keep.any():
        return f"the held-out part has no frequency between {lo:.3g} and {hi:.3g} Hz, where it shows", ""
    project = lambda v: np.fft.irfft(np.fft.rfft(v[ho]) * keep, n)   # noqa: E731
    p = improvement_p_value(project(state.y), project(before), project(after), state.noise_rms)
    if p >= config.alpha:
        return (f"its held-out improvement is not between {lo:.3g} and {hi:.3g} Hz, where it shows (p = {p:.2g} "
                f">= {config.alpha:g} there): a resonance needs the drive to excite it or the stage to ring "
                "after a move; elsewhere it acts like a lag"), ""
    return "", f"between {lo:.3g} and {hi:.3g} Hz of the held-out part (p = {p:.2g} there)"


def effects_signature(state: RecordingState, effects: list, n: int) -> np.ndarray:
    """(n,) the change ``effects`` ((name or Candidate, values)) make to the state's nominal together.

    Transforms of the drive act one after the other (a delay of a low-passed drive: the
    delay acts on the attenuated signal), so two or more of them are composed and passed
    through the nominal once; a delay among them acts last, as the nominal delays
    (``Nominal.delay_transform``), on the prediction the others changed: for a time-invariant
    stage N(D R x) = D[N(R x)], and the delay is then the one judged alone (the user's
    simulation shifted band-limited, not its surrogate's answer to an interpolated drive). One
    transform alone keeps its own signature; the output-side effects add theirs.
    """
    pairs = [(by_name(c) if isinstance(c, str) else c, values) for c, values in effects]
    drives = [(cand, values) for cand, values in pairs if cand.drive is not None]
    total = np.zeros(n)
    for cand, values in pairs:
        if not (len(drives) > 1 and cand.drive is not None):
            total += cand.signature(state.nominal, values, state.context, n)
    if len(drives) > 1:
        delays = [values["delay_s"] for cand, values in drives if cand.shift]
        rest = [(cand, values) for cand, values in drives if not cand.shift]
        if len(rest) == 1:
            changed = rest[0][0].signature(state.nominal, rest[0][1], state.context, n)
        else:
            def compose(u):
                for cand, values in rest:
                    u = cand.drive(values, state.context, u)
                return u
            changed = (state.nominal.linear_drive_difference(compose, n) if all(c.linear for c, _ in rest)
                       else state.nominal.surrogate_difference(compose(state.nominal.x[:n]), n))
        if delays:
            before = state.nominal.prediction[:n]
            changed = state.nominal.delay_transform(sum(delays) / state.sample_time)(before + changed) - before
        total += changed
    return total


def signatures(states, effects: list, n_of=lambda s: s.split.n) -> list[np.ndarray]:
    """Per recording, the change of ``effects`` ((name, values)) over its first n samples."""
    return [effects_signature(s, effects, n_of(s)) for s in states]


def fit_values(state: RecordingState, cands: list[Candidate], starts: list[dict], fixed_spec: list,
               config: DiagnosisConfig, profile: Profile | None = None):
    """Least squares of the profile residual over the candidates' parameters (jointly), the
    ``fixed_spec`` effects ((name, values)) held beside them.

    Held and fitted effects change the nominal together (:func:`effects_signature`): two
    transforms of the drive are composed, so a held drive effect is passed through the nominal
    again with each trial value of a fitted one; the rest of what is held is computed once.
    ``profile``: the state's own unless another is given; for a shift or a clip of a
    simulation that is a measurement (``Candidate.apart``), the better of two fits
    (:func:`fit_apart`). Returns (values by candidate, SSE on the profile fitted, the parameter
    at a bound or ""), or (None, None, None) if the fit failed from every start.
    """
    if profile is None:
        if state.fits_apart(cands):
            return fit_apart(state, cands, starts, fixed_spec, config)[:3]
        profile = state.profile
    ctx = state.context
    params = [(c, p) for c in cands for p in c.params(ctx)]
    n = state.split.n_train
    composed, once = _held_apart(fixed_spec, cands)
    fixed_train = effects_signature(state, once, n)

    def values_of(z):
        out = {c.name: {} for c in cands}
        for (c, p), zi in zip(params, z):
            out[c.name][p.key] = p.from_z(zi)
        return out

    def residual(z):
        vals = values_of(z)
        return profile.residual(fixed_train + effects_signature(
            state, [*composed, *((c, vals[c.name]) for c in cands)], n))

    given = [np.array([p.to_z(min(max(start[c.name][p.key], p.lower), p.upper)) for c, p in params])
             for start in starts]
    grid = scan_starts([p for _, p in params], config) if len(cands) == 1 else []
    best, at_bound = least_squares_from_starts(residual, [(c.name, p) for c, p in params], given + grid, config,
                                               keep=len(given) if grid else None)
    if best is None:
        return None, None, None
    return values_of(best.x), 2.0 * float(best.cost), at_bound[-1] if at_bound else ""


def _held_apart(fixed_spec: list, cands: list[Candidate]) -> tuple[list, list]:
    """The held effects split into those evaluated with every trial value (drive transforms,
    where with the candidates' there are two or more to compose) and those computed once.
    """
    drive_held = [e for e in fixed_spec if by_name(e[0]).drive is not None]
    if len(drive_held) + sum(c.drive is not None for c in cands) > 1:
        return drive_held, [e for e in fixed_spec if by_name(e[0]).drive is None]
    return [], list(fixed_spec)


def fit_apart(state: RecordingState, cands: list[Candidate], starts: list[dict], fixed_spec: list,
              config: DiagnosisConfig):
    """A shift or a clip (``Candidate.apart``) of a simulation that is a measurement, fitted
    twice: beside the simulation's offset and gain alone (``RecordingState.calibration_profile``),
    as a model-free check measures it, and beside all its directions; the second only if those
    directions earn their keep beside the first fit (the training BIC, on equal weights, lower
    with them at its values). Returns :func:`fit_values`' triple and whether the calibration
    alone was chosen: the effect is then judged beside it too (:func:`predict`).

    Compared at one shift: with the directions taking the lag's signature the cost
    hardly bends in the shift, and the cross-term of two runs' noise (0.7 % of it over 19 000
    samples) moved a 4.4-sample lag to 3.8 at a lower cost.

    A second run of the actuator differs from the recording by the lag and its noise: the
    directions then add nothing at the lag the first fit finds, and would only let a wider
    loop take most of it (99.7 % of a 4.4-sample lag under a 20 Hz sine). A noisy simulation
    whose parameters are a few per cent off needs them: fitted without, the delay takes up
    that mismatch, and a low-pass fitted with them had beaten it (own-family blind study,
    three delays of 4.7-5.0 x the noise).

    A clip is the same case: a free-weight MPI surrogate's superposition weights are a static
    nonlinearity, and they flatten its top on the training part; judged with them re-fitted
    beside it, a saturation 5.8 x the noise between two copies of the shared recording
    improved the held-out part by 0.3 % (missed), judged beside the calibration it was named.
    """
    beside_calibration = state.calibration_profile
    calibrated = fit_values(state, cands, starts, fixed_spec, config, profile=beside_calibration)
    if calibrated[0] is None:
        return (*fit_values(state, cands, starts, fixed_spec, config, profile=state.profile), False)
    n = state.split.n_train
    even = state.equal_weight_profile

    def sse(profile, values):
        e = profile.residual(effects_signature(state, [*fixed_spec, *((c, values[c.name]) for c in cands)], n))
        return float(e @ e)
    m = even.r.shape[0]
    extra = even.q.shape[1] - beside_calibration.q.shape[1]
    sse_c, sse_d = sse(beside_calibration, calibrated[0]), sse(even, calibrated[0])
    if sse_c > 0 and sse_d > 0 and m * math.log(sse_d / sse_c) + extra * math.log(m) < 0:
        # (fitted only now: where the calibration suffices, as for a second run, it is not needed)
        directed = fit_values(state, cands, starts, fixed_spec, config, profile=state.profile)
        if directed[0] is not None:
            return (*directed, False)
    return (*calibrated, True)


def scan_starts(params: list, config: DiagnosisConfig) -> list[np.ndarray]:
    """z vectors on a grid over the whole range of ``params`` (Param, in their search scale):
    a fit searched only from a few fixed starts ended at a bound of its range wherever the cost
    had a second valley nearer them (a mode fitted at 450 Hz and the bound of its damping).
    The lowest-cost points of the scan and of the candidate's own starts are searched from
    (``config.scan_points``: per parameter of one, and of two; none for more).
    """
    if len(params) not in (1, 2):
        return []
    counts = (config.scan_points[0],) if len(params) == 1 else config.scan_points[1]
    axes = [p.to_z(p.lower) + (np.arange(k) + 0.5) / k * (p.to_z(p.upper) - p.to_z(p.lower))
            for p, k in zip(params, counts)]
    return [np.array(z) for z in np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(params), -1).T]


def least_squares_from_starts(residual, params: list, starts: list, config: DiagnosisConfig,
                              keep: int | None = None):
    """The bounded least-squares fit of ``residual`` over ``params`` ((effect name, Param) pairs,
    searched in their z scale) from each start (z vectors); the best solution (None if every
    start failed) and, for each parameter that ended within ``config.bound_tolerance`` of a
    bound, why ("NAME KEY = V is at its bound [LO, HI]"). ``keep``: only from the ``keep``
    starts of lowest cost (one evaluation each decides; the searches cost tens).
    """
    lo = np.array([p.to_z(p.lower) for _, p in params])
    hi = np.array([p.to_z(p.upper) for _, p in params])
    starts = [np.clip(z0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo)) for z0 in starts]
    if keep is not None and len(starts) > keep:
        def cost(z0):
            try:
                r = residual(z0)
            except (ValueError, FloatingPointError):
                return np.inf
            return float(r @ r) if np.all(np.isfinite(r)) else np.inf
        costs = [cost(z0) for z0 in starts]
        starts = [starts[i] for i in np.argsort(costs, kind="stable")[:keep]]
    best = None
    for z0 in starts:
        try:
            sol = least_squares(residual, z0, bounds=(lo, hi), method="trf", diff_step=1e-3,
                                max_nfev=config.search_evaluations)
        except (ValueError, FloatingPointError):
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        return None, []
    if len(params) == 1:
        best = polished(residual, best, [float(z[0]) for z in starts], float(lo[0]), float(hi[0]))
    tol = config.bound_tolerance * (hi - lo)
    return best, [f"{name} {p.key} = {p.from_z(z):.4g} is at its bound [{p.lower:.4g}, {p.upper:.4g}]"
                  for (name, p), z, a, b, t in zip(params, best.x, lo, hi, tol) if z <= a + t or z >= b - t]


def polished(residual, best, grid: list[float], lo: float, hi: float):
    """A one-parameter fit polished by Brent's method on the cost itself, between the starts
    (or bounds) on either side of the least-squares solution ``best``; ``best`` with the lower cost.

    Gauss-Newton stalls where the residual's Jacobian carries noise the parameter moves: a
    simulation that is a second real run, shifted by a delay, shifts its own noise, whose
    derivative (seven times the motion's on the shared recording) makes the curvature it
    assumes far larger than the cost's. A 6-sample lag stopped at its start ("xtol") while
    the cost still fell towards 6.75.
    """
    z = float(best.x[0])
    below = [g for g in grid if g < z - 1e-12]
    above = [g for g in grid if g > z + 1e-12]
    a, b = (max(below) if below else lo), (min(above) if above else hi)

    def cost(v):
        try:
            r = residual(np.array([v]))
        except (ValueError, FloatingPointError):
            return np.inf
        return float(r @ r) if np.all(np.isfinite(r)) else np.inf
    if not b > a:
        return best
    found = minimize_scalar(cost, bounds=(a, b), method="bounded", options={"xatol": 1e-4 * (hi - lo)})
    if not (found.success and found.fun < 2.0 * best.cost):
        return best
    out = copy.copy(best)
    out.x, out.cost = np.array([float(found.x)]), 0.5 * float(found.fun)
    return out


def predict(state: RecordingState, effects: list[tuple[str, dict]], calibration_only: bool = False
            ) -> tuple[np.ndarray, np.ndarray]:
    """Whole-recording prediction of the nominal with ``effects`` and its re-fitted own
    directions (or its offset and gain alone: :func:`fit_apart`); and the training signature.
    """
    n, total = state.split.n, state.split.n_train
    s_full = effects_signature(state, effects, n)
    profile, jacobian = ((state.calibration_profile, state.nominal.calibration_directions()) if calibration_only
                         else (state.profile, state.jacobian))
    d = profile.coefficients(s_full[:total])
    return state.nominal.prediction + profile.scale(s_full[:total]) * s_full + jacobian @ d, s_full[:total]


def model(state: RecordingState, effects: list[tuple[str, dict]]) -> tuple[np.ndarray, float]:
    """The nominal with ``effects`` (held at their values): whole-recording prediction and training profile SSE."""
    prediction, fixed_train = predict(state, effects)
    e = state.profile.residual(fixed_train)
    return prediction, float(e @ e)


def trial(state: RecordingState, cand: Candidate, fixed_spec: list, config: DiagnosisConfig,
          base: tuple[np.ndarray, float] | None = None) -> Trial:
    """``cand`` fitted on top of the ``fixed_spec`` effects ((name, values) pairs) and judged
    against ``base`` (prediction, training SSE): the state's current model unless given.
    """
    before, sse_before = (state.prediction, state.sse) if base is None else base
    reason = cand.unavailable(state.context)
    if reason:
        return Trial(cand, reason=f"not applicable: {reason}")
    starts = [{cand.name: s} for s in cand.starts(state.context)]
    calibration_only = False
    try:
        if state.fits_apart([cand]):
            values, sse, at_bound, calibration_only = fit_apart(state, [cand], starts, fixed_spec, config)
        else:
            values, sse, at_bound = fit_values(state, [cand], starts, fixed_spec, config)
    except ValueError as exc:
        return Trial(cand, reason=f"fit failed: {exc}")
    if values is None:
        return Trial(cand, reason="fit failed from every start")
    prediction, signature_train = predict(state, [*fixed_spec, (cand.name, values[cand.name])], calibration_only)
    if state.fits_apart([cand]):
        e = state.profile.residual(signature_train)     # (the SSE the BIC compares: on the state's profile)
        sse = float(e @ e)
    k = len(cand.params(state.context))
    why_not, shown = where_shown(state, cand, values[cand.name], before, prediction, config)
    return decide(Trial(cand, values[cand.name], prediction, sse,
                        compare(state.heldout, before, prediction, sse_before, sse, k, config),
                        train_score=state.train_score(before, prediction), at_bound=at_bound,
                        unconfirmable=why_not, shown=shown),
                  config)


def trials(state: RecordingState, pool: list[Candidate], fixed_spec: list, config: DiagnosisConfig, jobs: int = 1,
           progress=None) -> list[Trial]:
    """Every candidate of ``pool`` (each independent), on ``jobs`` forked processes; in ``pool``'s order."""
    return try_candidates(_trial_of, (state, fixed_spec, config), pool, jobs, progress)


def _trial_of(state: RecordingState, fixed_spec: list, config: DiagnosisConfig, cand: Candidate) -> Trial:
    return trial(state, cand, fixed_spec, config)
