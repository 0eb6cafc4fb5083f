# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The semi-real pair study (issue 28): a real recording as the simulation, a copy of it as the real run.

    blind_pair --recording REAL.csv --out DIR [--cases 24] [--seed 0] [--jobs 2 | --scheduler ADDRESS]

What a user with two runs of one drive has: the recording is given as ``--sim``, and the
``--real`` run is a copy of it with fresh noise of the recorded kind and, in most cases, one
effect concealed: a fractional lag (the output shifted by a fraction of samples, band-limited),
a drift, or a saturation of the actuator's motion. The no-effect cases are the copy alone:
they must stay silent. Sizes are drawn at 0.5-10 times the recording's noise floor.

A **repeat-like copy** keeps what the actuator did, its switch-on step and ringing included
(a second run of the same drive repeats them), and adds fresh sensor noise: Gaussian, shaped
to the Welch spectrum of the recording's noise (over its longest hold, where the output is
noise about a constant; without a hold, the residual of an MPI fit above ``NOISE_BAND`` times
the drive frequency), at sqrt(2) times its rms, so that the copy and the recording differ by
as much noise as two independent runs do. (Until 2026-12-21 the copy replaced everything above
``NOISE_BAND`` times the drive frequency by random phases: that randomised the switch-on step's
ringing and its spectral leakage too, 5 x the noise floor, and hid every lag.) The lag is
written here by the phase of the DFT of the recording and its mirror image, apart from the
diagnosis' own code; it shifts the recording's own noise too.

Scoring: the concealed effect named, its key parameter within 20 % (a lag within 5 % or 0.1
sample, a saturation's level within 20 % of its depth below the largest motion); anything named
in a no-effect case, or beside the concealed effect, is a false alarm.
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np
from scipy import signal

from piezo_recordings.recording import load_csv

from .. import scale_out
from ..api import diagnose
from ..nominal import MPINominal
from ..signals import drive_changes
from ..statistics import noise_floor
from .blind_real import drive_frequency

EFFECTS = ("time_delay", "output_drift", "saturation", "none")
RATIO_RANGE = (0.5, 10.0)
#: Without a hold, the residual of an MPI fit above this multiple of the drive frequency is taken as noise.
NOISE_BAND = 20.0
#: The shortest hold (samples) whose output is taken as the recording's noise.
MIN_HOLD = 1024


def recorded_noise(x: np.ndarray, y: np.ndarray, motion: np.ndarray, sample_time: float) -> np.ndarray:
    """Samples of the recording's sensor noise: ``y`` detrended over its longest hold (``x``
    constant for at least ``MIN_HOLD`` samples), else the residual ``y - motion`` above
    ``NOISE_BAND`` times the drive frequency.
    """
    edges = np.concatenate([[-1], drive_changes(x), [x.size - 1]])
    longest = int(np.argmax(np.diff(edges)))
    start, stop = edges[longest] + 2, edges[longest + 1]          # the hold's samples, the step's left out
    if stop - start >= MIN_HOLD:
        return signal.detrend(y[start:stop])
    f = np.fft.rfftfreq(y.size, sample_time)
    spectrum = np.fft.rfft(y - motion)
    spectrum[f <= NOISE_BAND * drive_frequency(x, sample_time)] = 0.0
    return np.fft.irfft(spectrum, y.size)


def fresh_noise(noise: np.ndarray, size: int, rms: float, rng) -> np.ndarray:
    """``size`` samples of Gaussian noise of rms ``rms``, its spectrum shaped to the Welch spectrum of ``noise``."""
    f_noise, density = signal.welch(noise, nperseg=min(noise.size, 1024))
    spectrum = np.fft.rfft(rng.standard_normal(size)) * np.sqrt(np.interp(np.fft.rfftfreq(size), f_noise, density))
    shaped = np.fft.irfft(spectrum, size)
    return shaped * (rms / float(np.sqrt(np.mean(shaped ** 2))))


def lagged(y: np.ndarray, samples: float) -> np.ndarray:
    """``y(k - samples)``, band-limited: the phase of the DFT of ``y`` and its mirror image."""
    ext = np.concatenate([y, y[::-1]])
    return np.fft.irfft(np.fft.rfft(ext) * np.exp(-2j * np.pi * np.fft.rfftfreq(ext.size) * samples), ext.size)[
        :y.size]


def conceal(name: str, t, copy, motion, strength: float):
    """(y', parameters): ``copy`` (the recording's output) with the effect of ``strength`` (its own scale)."""
    if name == "time_delay":
        return lagged(copy, strength), {"delay_s": strength * float(t[1] - t[0])}
    if name == "output_drift":
        return copy + strength * t, {"drift_per_s": strength}
    if name == "saturation":
        level = float(np.max(motion) - strength)
        return copy + np.minimum(motion, level) - motion, {"level": level}
    return copy, {}


def _strength(name, target_rms, t, copy, motion):
    """The strength whose change of the copy has rms ``target_rms`` (bisection; monotone)."""
    if name == "none":
        return 0.0
    lo, hi = {"time_delay": (1e-3, 50.0), "output_drift": (1e-9 * np.ptp(copy), 0.5 * np.ptp(copy) / t[-1]),
              "saturation": (1e-9 * np.ptp(copy), 0.3 * np.ptp(copy))}[name]
    size = lambda s: float(np.sqrt(np.mean((conceal(name, t, copy, motion, s)[0] - copy) ** 2)))  # noqa: E731
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if size(mid) < target_rms else (lo, mid)
    return math.sqrt(lo * hi)


def make_cases(path, n_cases: int, seed: int) -> list[dict]:
    """``n_cases`` pairs: the recording (the simulation) and a repeat-like copy with an effect or none."""
    rec = load_csv(path)
    t, x, y, ts = rec.t - rec.t[0], rec.x, rec.y, rec.sample_time
    noise = noise_floor(y)
    motion = MPINominal.fit(x, y, slice(0, x.shape[0]), ts).predict(x)
    recorded = recorded_noise(x, y, motion, ts)
    rng, noise_rng = np.random.default_rng(seed), np.random.default_rng([seed, 1])    # sizes apart from noise
    cases = []
    for i in range(n_cases):
        name = EFFECTS[i % len(EFFECTS)]
        ratio = float(math.exp(rng.uniform(math.log(RATIO_RANGE[0]), math.log(RATIO_RANGE[1]))))
        strength = _strength(name, ratio * noise, t, y, motion)
        changed, params = conceal(name, t, y, motion, strength)
        size = float(np.sqrt(np.mean((changed - y) ** 2)))
        real = changed + fresh_noise(recorded, y.size, math.sqrt(2.0) * float(np.std(recorded)), noise_rng)
        cases.append({"index": i, "effect": None if name == "none" else name, "t": t, "x": x, "sim": y, "real": real,
                      "params": params, "ratio": size / noise, "motion_max": float(np.max(motion)),
                      "sample_time": ts})
    return cases


def run_case(args) -> dict:
    case, out = args
    d = out / f"case_{case['index']:03d}"
    d.mkdir(parents=True, exist_ok=True)
    paths = {}
    for role in ("real", "sim"):
        paths[role] = d / f"{role}.csv"
        np.savetxt(paths[role], np.column_stack([case["t"], case["x"], case[role]]), delimiter=",", header="t,x,y",
                   comments="", fmt="%.10g")
    report = diagnose(paths["real"], paths["sim"], out=d / "report", figures=False).to_dict()
    return {**{k: case[k] for k in ("index", "effect", "params", "ratio", "motion_max", "sample_time")},
            "named": [e["name"] for e in report["effects"]],
            "found": {e["name"]: e["params"] for e in report["effects"]},
            "unconfirmed": [u["name"] for u in report["unconfirmed"]], "verdict": report["verdict"],
            "elapsed_s": report["elapsed_s"]}


def param_ok(r: dict) -> bool:
    """The concealed effect's key parameter within the study's tolerance."""
    name, found, truth = r["effect"], r["found"][r["effect"]], r["params"]
    if name == "time_delay":
        err = abs(found["delay_s"] - truth["delay_s"]) / r["sample_time"]
        return err <= max(0.1, 0.05 * truth["delay_s"] / r["sample_time"])
    if name == "saturation":
        return abs(found["level"] - truth["level"]) <= 0.2 * (r["motion_max"] - truth["level"])
    return abs(found["drift_per_s"] - truth["drift_per_s"]) <= 0.2 * abs(truth["drift_per_s"])


def score(results: list[dict]) -> dict:
    rows = []
    for r in results:
        right = r["effect"] is not None and r["effect"] in r["named"]
        extra = [n for n in r["named"] if n != r["effect"]]
        rows.append({**r, "named_right": right, "param_ok": right and param_ok(r), "false_alarm": bool(extra)})
    hidden = [r for r in rows if r["effect"]]
    judged = [r for r in hidden if r["ratio"] >= 3.0]
    none = [r for r in rows if not r["effect"]]
    return {"cases": len(rows), "with_effect": len(hidden), "names_right": sum(r["named_right"] for r in hidden),
            "judged_ge_3": len(judged), "names_right_ge_3": sum(r["named_right"] for r in judged),
            "params_right": sum(r["param_ok"] for r in hidden), "none_cases": len(none),
            "false_alarms_none": sum(r["false_alarm"] for r in none),
            "extra_names": sum(r["false_alarm"] for r in hidden), "rows": rows}


def markdown(s: dict) -> str:
    lines = [f"Names right {s['names_right']}/{s['with_effect']} (size >= 3 x noise: {s['names_right_ge_3']}/"
             f"{s['judged_ge_3']}), key parameter right {s['params_right']}; false alarms in the no-effect copies "
             f"{s['false_alarms_none']}/{s['none_cases']}; effects named beside the concealed one: "
             f"{s['extra_names']}.", "",
             "| case | concealed | size (x noise) | injected | named | found |", "|---|---|---|---|---|---|"]
    for r in s["rows"]:
        injected = ", ".join(f"{k} {v:.4g}" for k, v in r["params"].items()) or "-"
        found = "; ".join(f"{n}: " + ", ".join(f"{k} {v:.4g}" for k, v in p.items() if not isinstance(v, str))
                          for n, p in r["found"].items()) or "-"
        lines.append(f"| {r['index']} | {r['effect'] or 'none'} | {r['ratio']:.1f} | {injected} | "
                     f"{', '.join(r['named']) or 'none'} | {found} |")
    return "\n".join(lines) + "\n"


def run_study(recording, out: pathlib.Path, cases: int, seed: int = 0, jobs: int = 2, scheduler: str | None = None,
              only=None, progress: bool = True) -> dict:
    """Make, diagnose and score the pairs (those whose index is in ``only``, if given)."""
    work = [c for c in make_cases(recording, cases, seed) if only is None or c["index"] in only]
    out.mkdir(parents=True, exist_ok=True)
    results = scale_out.map_in_order(run_case, [(c, out) for c in work], jobs, scheduler, desc="pair cases",
                                     progress=progress)
    summary = score(results)
    (out / "results.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    (out / "summary.md").write_text(markdown(summary))
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="blind_pair", description=__doc__.splitlines()[0])
    ap.add_argument("--recording", type=pathlib.Path, required=True)
    ap.add_argument("--cases", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    scale_out.add_arguments(ap)
    ap.add_argument("--out", type=pathlib.Path, required=True)
    args = ap.parse_args(argv)
    scale_out.check_arguments(ap, args)
    run_study(args.recording, args.out, args.cases, args.seed, args.jobs, args.scheduler)
    print((args.out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
