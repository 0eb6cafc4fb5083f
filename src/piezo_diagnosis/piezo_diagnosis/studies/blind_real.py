# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Prove the diagnosis on a real recording: effects concealed in it, found blind.

    blind-real --recording REAL.csv --out DIR [--cases 16] [--seed 0] [--jobs 2 | --scheduler tcp://host:8786]

The untouched recording is diagnosed first: what it reports (its own lag, say) is its
baseline. Then each case conceals one effect in a copy of it, at 0.5-10 times the
recording's noise floor, and the diagnosis sees only that copy (``--real`` alone):

- ``time_delay``: the output delayed by k samples (y(t - k T_s));
- ``amplifier_bandwidth``: a continuous first-order low-pass between the recorded drive and
  the actuator, written into the drive as its inverse (the recorded x becomes
  u = x + dx/dt / (2 pi f_c), band-limited, so LP[u] is what the actuator saw: the
  recording's own drive);
- ``output_drift``: y + d t;
- ``saturation``: the actuator's motion clipped at a level below its largest value;
- ``actuator_dynamics``: the actuator's motion through a second-order resonance (unity gain,
  rest at y(0)).

The sensor's noise comes after the actuator, so it must be neither filtered with the motion
nor clipped with it (clipping the noisy samples would make the clipped stretch noise-free and
pull its mean below the level): the resonance and the saturation act on the motion as a
free-weight MPI identified on the untouched recording describes it, y' = y + (O[M[x]] - M[x]),
and the recording's noise (and whatever M misses) is kept as it was. A saturation's depth is
measured below the largest motion, max M[x].

Each effect's size is the rms change it makes to the output. For the drive low-pass that
change is not in the recording (the actuator's output is the recording's own): it is
measured through a free-weight MPI identified on the untouched recording, as the output for
the recorded drive minus the output for the drive without the low-pass, M[x] - M[LP^-1 x].
(The recorded drive's own steps, one at the switch-on, become spikes in LP^-1 x; measured
on the drive itself, they made every low-pass look large.) M is the same model that carries
the resonance; it serves to size and to shape, never as the recording's output.

Rate-dependent hysteresis is not concealed: it cannot be written into a recording without
a model of the actuator, which would make the study a simulation again.

Scoring: the injected effect must be named, with its key parameter within 20 % (a delay
within one sample) of the injected value -- for an effect the untouched recording already
shows (its own lag), of the injected value on top of it. An effect named on a copy that is
not injected, and not in the baseline with the baseline's parameter, is a false alarm.
Candidates the report lists as possible but not confirmed are scored apart (``score``).
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np
from scipy import signal

from piezo_hysteresis.physics import processors as effects
from piezo_recordings.recording import load_csv

from .. import scale_out
from ..api import diagnose
from ..candidates import by_name
from ..nominal import MPINominal
from ..statistics import noise_floor
from .figures import blind_real_figure

EFFECTS = ("time_delay", "amplifier_bandwidth", "output_drift", "saturation", "actuator_dynamics")
RATIO_RANGE = (0.5, 10.0)
KEY = {"time_delay": "delay_s", "amplifier_bandwidth": "cutoff_hz", "output_drift": "drift_per_s",
       "saturation": "level", "actuator_dynamics": "resonance_hz"}


def drive_frequency(x: np.ndarray, sample_time: float) -> float:
    """The drive's dominant frequency (Welch peak) [Hz]."""
    f, p = signal.welch(x - x.mean(), fs=1.0 / sample_time, nperseg=min(x.size, 2 ** 15))
    return float(f[1 + int(np.argmax(p[1:]))])


def conceal(name: str, t, x, y, strength: float, sample_time: float, f_drive: float, motion=None):
    """(x', y', parameters) with the effect of the given strength (its own scale); ``motion``
    is the actuator's noise-free output M[x] (for the resonance).
    """
    if name == "time_delay":
        k = max(1, int(round(strength)))
        return x, np.concatenate([np.full(k, y[0]), y[:-k]]), {"delay_s": k * sample_time}
    if name == "amplifier_bandwidth":
        fc = strength * f_drive
        # LP[u] = x for the continuous low-pass 1 / (1 + s / w_c): U = X (1 + j f / f_c), on the
        # spectrum of x and its mirror image (continuous at both ends). A sampled low-pass' own
        # inverse is no generator: the bilinear one's has its pole at z = -1, and the
        # recording's switch-on step then alternated at the Nyquist rate to its end.
        v = x - x[0]
        mirrored = np.concatenate([v, v[::-1]])
        f = np.fft.rfftfreq(mirrored.size, sample_time)
        u = np.fft.irfft(np.fft.rfft(mirrored) * (1 + 1j * f / fc), mirrored.size)[:x.size]
        return u + x[0], y, {"cutoff_hz": fc}
    if name == "output_drift":
        return x, y + strength * t, {"drift_per_s": strength}
    if name == "saturation":
        level = float(np.max(motion) - strength)
        return x, y + np.minimum(motion, level) - motion, {"level": level}
    if name == "actuator_dynamics":
        fr, zeta = strength, 0.3
        dyn = effects.SecondOrderDynamics(fr, zeta, sample_time)
        return x, y + dyn(motion - motion[0]) + motion[0] - motion, {"resonance_hz": fr, "damping_ratio": zeta}
    raise ValueError(name)


def strength_for_ratio(name, target_rms, t, x, y, ts, f_drive, actuator=None, recorded=None):
    """The strength whose change of y (or, for the drive, its effect) has rms ``target_rms``, and
    the size it makes (a delay: the first whole number of samples at least that large).
    ``actuator`` is the untouched recording's MPI and ``recorded`` its output M[x].
    """

    def size(s):
        x2, y2, _ = conceal(name, t, x, y, s, ts, f_drive, recorded)
        if name == "amplifier_bandwidth":
            # The actuator's output is unchanged; the mismatch is what the drive without the
            # low-pass would have given, through the untouched recording's own MPI.
            return float(np.sqrt(np.mean((recorded - actuator.predict(x2)) ** 2)))
        return float(np.sqrt(np.mean((y2 - y) ** 2)))
    if name == "time_delay":
        k = next((k for k in range(1, 400) if size(k) >= target_rms), 400)
        return float(k), size(k)
    # Monotone in the strength: bisection on a log scale, from the end of the smallest change
    # (a low-pass or a resonance the higher the smaller: from 0.4 / T_s, below Nyquist, down to
    # 1.5 x the drive frequency; ending at 0.1 / T_s had pinned every resonance of a 200 Hz
    # recording at 20 Hz, 13.7 x its noise, whatever size was drawn).
    lo, hi = {"amplifier_bandwidth": (0.4 / (ts * f_drive), 1.5),
              "output_drift": (1e-9 * np.ptp(y), 0.5 * np.ptp(y) / t[-1]),
              "saturation": (1e-9 * np.ptp(y), 0.3 * np.ptp(y)),
              "actuator_dynamics": (0.4 / ts, 1.5 * f_drive)}[name]
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if size(mid) < target_rms:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi), size(math.sqrt(lo * hi))


def make_cases(path: pathlib.Path, n_cases: int, seed: int, only=None) -> list[dict]:
    """The untouched recording (index 0) and ``n_cases - 1`` concealed cases (or those of
    them whose index is in ``only``).
    """
    rec = load_csv(path)
    t, x, y, ts = rec.t - rec.t[0], rec.x, rec.y, rec.sample_time
    noise = noise_floor(y)
    f_drive = drive_frequency(x, ts)
    rng = np.random.default_rng(seed)
    actuator = motion = None
    cases = [{"index": 0, "effect": None, "x": x, "y": y, "t": t, "params": {}, "ratio": 0.0}]
    for i in range(1, n_cases):
        name = EFFECTS[(i - 1) % len(EFFECTS)]
        ratio = float(math.exp(rng.uniform(math.log(RATIO_RANGE[0]), math.log(RATIO_RANGE[1]))))
        if only is not None and i not in only:
            continue                      # the same draws as the whole study
        if actuator is None and name in ("amplifier_bandwidth", "saturation", "actuator_dynamics"):
            actuator = MPINominal.fit(x, y, slice(0, x.shape[0]), ts)
            motion = actuator.predict(x)
        strength, size = strength_for_ratio(name, ratio * noise, t, x, y, ts, f_drive, actuator, motion)
        ratio = size / noise              # as made (a delay is a whole number of samples; bounds)
        x2, y2, params = conceal(name, t, x, y, strength, ts, f_drive, motion)
        cases.append({"index": i, "effect": name, "x": x2, "y": y2, "t": t, "params": params, "ratio": ratio,
                      "motion_max": None if motion is None else float(np.max(motion))})
    return cases


def run_case(args) -> dict:
    case, out = args
    d = out / f"case_{case['index']:03d}"
    d.mkdir(parents=True, exist_ok=True)
    csv = d / "real.csv"
    np.savetxt(csv, np.column_stack([case["t"], case["x"], case["y"]]), delimiter=",", header="t,x,y", comments="",
               fmt="%.10g")
    report = diagnose(csv, out=d / "report", figures=False).to_dict()
    return {"index": case["index"], "effect": case["effect"], "params": case["params"], "ratio": case["ratio"],
            "sample_time": float(case["t"][1] - case["t"][0]), "motion_max": case.get("motion_max"),
            "named": [e["name"] for e in report["effects"]],
            "found": {e["name"]: e["params"] for e in report["effects"]},
            "equivalent_params": {q["name"]: q["params"] for e in report["effects"] for q in e["equivalent"]},
            "unconfirmed": [u["name"] for u in report["unconfirmed"]],
            "unconfirmed_params": {u["name"]: u["params"] for u in report["unconfirmed"]},
            "verdict": report["verdict"], "elapsed_s": report["elapsed_s"],
            "nrmse_final": report["final"]["nrmse_holdout"],
            "nrmse_plain": report["baseline"]["plain_play_nrmse_holdout"]}


def _param_error(name: str, found: dict, r: dict, own: dict) -> tuple[float, bool]:
    """The key parameter's error and whether it is within the study's tolerance."""
    key = KEY[name]
    found_v, truth = found[key], r["params"][key]
    if name == "time_delay":
        found_v -= own.get(name, {}).get(key, 0.0)              # on top of the recording's own lag
        err = abs(found_v - truth) / r["sample_time"]            # in samples
        return err, err <= 1.0
    if name == "saturation":                  # the clipped depth below the largest motion
        err = abs(found_v - truth) / (r["motion_max"] - truth)
    else:
        err = abs(found_v - truth) / abs(truth)
    return err, err <= 0.2


def _moved(name: str, found: dict, own: dict, r: dict) -> bool:
    """An effect the untouched recording shows too, named with a key parameter that moved beyond
    the tolerance: the injected effect under a wrong name, a false alarm.
    """
    key = by_name(name).key
    if key not in found or key not in own:
        return False
    if name == "time_delay":
        return abs(found[key] - own[key]) / r["sample_time"] > 1.0
    return abs(found[key] - own[key]) > 0.2 * abs(own[key])


def score(results: list[dict]) -> dict:
    """Each concealed case against the untouched recording's baseline.

    Named: the report's accepted effects contain the concealed one. Named as possible: it is
    not accepted but among the report's unconfirmed candidates (supported by the training
    part, not decided by the held-out part) with its key parameter right; scored apart, never
    as named. The recording's own effects (accepted or unconfirmed in the untouched
    recording) are the baseline an injected effect is measured on top of, and are no false
    alarm.
    """
    base = next(r for r in results if r["effect"] is None)
    own = {**base["unconfirmed_params"], **base["found"]}
    rows = []
    for r in results:
        if r["effect"] is None:
            continue
        name = r["effect"]
        named = name in r["named"]
        err, ok = (None, False)
        if named:
            err, ok = _param_error(name, r["found"][name], r, own)
        elif name in r["unconfirmed"]:
            err, ok = _param_error(name, r["unconfirmed_params"][name], r, own)
        possible = not named and name in r["unconfirmed"] and ok
        equivalent = not named and name in r["equivalent_params"] and \
            _param_error(name, r["equivalent_params"][name], r, own)[1]
        extra = [n for n in r["named"] if n != name and (n not in own or _moved(n, r["found"][n], own[n], r))]
        rows.append({**r, "named_right": named, "named_possible": possible, "named_equivalent": equivalent,
                     "false_alarm": bool(extra),
                     "extra": extra, "param_error": err, "param_ok": ok})
    judged = [c for c in rows if c["ratio"] >= 3.0]
    return {"baseline": {"named": base["named"], "found": own, "verdict": base["verdict"],
                         "nrmse_final": base["nrmse_final"], "nrmse_plain": base["nrmse_plain"]},
            "names_right": sum(c["named_right"] for c in rows), "cases": len(rows),
            "names_right_ge_3": sum(c["named_right"] for c in judged), "judged_ge_3": len(judged),
            "params_right": sum(c["param_ok"] for c in rows if c["named_right"]),
            "named_possible": sum(c["named_possible"] for c in rows),
            "named_equivalent": sum(c["named_equivalent"] for c in rows),
            "false_alarms": sum(c["false_alarm"] for c in rows),
            "rows": rows}


def markdown(summary: dict) -> str:
    lines = [f"Untouched recording: {summary['baseline']['verdict']}", "",
             "| case | concealed | size (x noise) | named | possible (unconfirmed) | "
             "key parameter: injected -> found (error) | other effects |",
             "|---|---|---|---|---|---|---|"]
    for c in summary["rows"]:
        key = KEY[c["effect"]]
        if c["param_error"] is not None:
            found = (c["found"] if c["named_right"] else c["unconfirmed_params"])[c["effect"]][key]
            unit = " samples" if c["effect"] == "time_delay" else ""
            err = f"{c['param_error']:.2f}{unit}" if c["effect"] == "time_delay" else f"{100 * c['param_error']:.1f} %"
            param = f"{c['params'][key]:.4g} -> {found:.4g} ({err}{'' if c['param_ok'] else ' ✗'})"
        else:
            param = "-"
        lines.append(f"| {c['index']} | {c['effect']} | {c['ratio']:.1f} | {', '.join(c['named']) or 'none'} | "
                     f"{', '.join(c['unconfirmed']) or '-'} | {param} | {', '.join(c['extra']) or '-'} |")
    lines += ["", f"Names right: {summary['names_right']}/{summary['cases']} (size >= 3 x noise: "
              f"{summary['names_right_ge_3']}/{summary['judged_ge_3']}); key parameter within 20 % (delay: 1 sample) "
              f"for {summary['params_right']} of those named; false alarms "
              f"{summary['false_alarms']}/{summary['cases']}. Not named but among the possible (unconfirmed) "
              f"candidates with the key parameter right: {summary['named_possible']}; listed as equivalent to the "
              f"named effect, with the key parameter right: {summary['named_equivalent']}."]
    return "\n".join(lines) + "\n"


def run_study(recording, out: pathlib.Path, cases: int, seed: int = 0, jobs: int = 2, scheduler: str | None = None,
              only=None, progress: bool = True) -> dict:
    """Conceal, diagnose and score ``cases`` cases (``make_cases``) on ``jobs`` local Dask workers (0: in
    this process) or the cluster at ``scheduler``; writes ``out/results.json`` and ``out/summary.md``.
    """
    work = make_cases(recording, cases, seed, only=only)
    out.mkdir(parents=True, exist_ok=True)
    results = scale_out.map_in_order(run_case, [(c, out) for c in work], jobs, scheduler, desc="semi-real cases",
                                     progress=progress)
    summary = score(results)
    (out / "results.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    (out / "summary.md").write_text(markdown(summary))
    blind_real_figure(summary, out / "fig_study.png",
                      f"semi-real study: effects concealed in {pathlib.Path(recording).name}, seed {seed}")
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="blind-real", description=__doc__.splitlines()[0])
    ap.add_argument("--recording", type=pathlib.Path, required=True)
    ap.add_argument("--cases", type=int, default=16, help="cases including the untouched recording")
    ap.add_argument("--seed", type=int, default=0)
    scale_out.add_arguments(ap)
    ap.add_argument("--out", type=pathlib.Path, required=True)
    args = ap.parse_args(argv)
    scale_out.check_arguments(ap, args)
    summary = run_study(args.recording, args.out, args.cases, args.seed, args.jobs, args.scheduler)
    print(markdown(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
