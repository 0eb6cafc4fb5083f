# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The recovery matrix: every effect crossed with drive families, rates and noise levels.

    blind_matrix --out DIR [--effects NAME ...] [--drives NAME ...] [--rates 1000 10000]
                 [--noise 0.002 0.008] [--seed 0] [--jobs 2]

Each cell is one recording of the project's stage with one effect added and its simulation,
the same stage without it (exact, noise-free): what a user with a good simulator sees. The
effects are written here, independently of the diagnosis and of the stage's own effect code,
the way a user would write them:

- a delay: the drive's formula evaluated at t - tau (exact at any fraction of a sample);
- an amplifier low-pass: ``scipy.signal.butter(1, fc, fs=...)`` on the drive;
- a mode on the displacement: ``scipy.signal.bilinear`` of w^2 / (s^2 + 2 zeta w s + w^2),
  prewarped at the mode (as ``butter`` prewarps its cutoff: its peak where the stage's is);
- a slew limit: a loop over the samples; a long creep: ``scipy.signal.lfilter``;
- a saturation ``numpy.clip``, a drift a ramp, a cross-coupling a gain on another axis;
- rate-dependent hysteresis (inside the actuator's play operators) alone through the stage's
  field: it has no form outside the hysteresis model.

The drives are written here too: steady sines, triangles, quintic moves between random levels
with dwells, smoothed steps with dwells, and multisines; each a formula of t, so that a delay
is exact. Each cell's parameter is drawn from the effect's physical range (seeded by the cell).

Scored per cell: ``right`` (named alone, its key parameter within tolerance: delays 0.3 samples,
cutoffs 15 %, mode frequencies 5 %, the rest 20 %); ``tied`` (another named, the truth listed as
its equivalent with its parameter right); ``bound`` (the truth's fit ended at a bound of its
range); ``extra`` (the truth named right, and something beside it); ``missed`` (nothing named);
``wrong``. Cells whose effect (what it adds beyond a gain and an offset of the simulation, which any
calibration takes) is below 3 x the noise rms are reported apart (``weak``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys

import numpy as np

from .. import scale_out
from ..api import diagnose

EFFECTS = ("time_delay", "amplifier_bandwidth", "actuator_dynamics", "slew_rate_limit", "rate_dependent_hysteresis",
           "long_creep", "saturation", "output_drift", "cross_coupling", "none")
DRIVES = ("sine", "triangle", "quintic", "steps", "multisine")
RATES = (1000, 10000)
NOISE = (0.002, 0.008)
#: Seconds per recording at each rate (60 000 and 40 000 samples).
DURATION = {1000: 30.0, 10000: 4.0}
#: Relative tolerance of each effect's key parameter (a delay's: in samples).
TOLERANCE = {"time_delay": 0.3, "amplifier_bandwidth": 0.15, "actuator_dynamics": 0.05}
KEY = {"time_delay": "delay_s", "amplifier_bandwidth": "cutoff_hz", "actuator_dynamics": "resonance_hz",
       "slew_rate_limit": "slew_v_per_s", "rate_dependent_hysteresis": "rate_gain_s_per_v",
       "long_creep": "time_constant_s", "saturation": "limit", "output_drift": "drift_per_s",
       "cross_coupling": "gain"}
AMPLITUDE_V = 5.0


# ---------------------------------------------------------------------------- drives
def _quintic(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s ** 2)


def drive_function(family: str, rate: int, rng: np.random.Generator, duration: float):
    """(a function of t [s] -> x [V] that holds x(0) for t < 0, its description)."""
    fast = rate >= 10000
    if family in ("sine", "triangle"):
        f = float(rng.choice((10.0, 100.0) if fast else (1.0, 10.0, 20.0)))
        if family == "sine":
            return (lambda t: AMPLITUDE_V * np.sin(2 * np.pi * f * np.maximum(t, 0.0))), f"{f:g} Hz sine"
        from scipy import signal
        return (lambda t: AMPLITUDE_V * signal.sawtooth(2 * np.pi * f * np.maximum(t, 0.0) + np.pi / 2, 0.5)
                ), f"{f:g} Hz triangle"
    if family == "multisine":
        freqs = np.array((2.0, 7.0, 23.0, 61.0) if not fast else (5.0, 23.0, 71.0, 190.0))
        phases = rng.uniform(0, 2 * np.pi, freqs.size)

        def unit(t):
            t = np.maximum(t, 0.0)[..., None]
            return np.sum(np.sin(2 * np.pi * freqs * t + phases) - np.sin(phases), axis=-1)
        # Its peak at 1.2 x the sines' amplitude, inside the amplifier's +-7.5 V.
        peak = float(np.max(np.abs(unit(np.arange(int(duration * rate)) / rate))))
        return (lambda t: 1.2 * AMPLITUDE_V / peak * unit(t)), "multisine " + "+".join(f"{v:g}" for v in freqs) + " Hz"
    if family in ("quintic", "steps"):
        moves = (0.04, 0.5) if family == "quintic" else ((0.0005, 0.002) if fast else (0.003, 0.008))
        dwells = (0.05, 0.6) if not fast else (0.02, 0.2)
        times, levels, lengths = [], [0.0], []
        t = 0.05
        while t < duration:
            move = float(rng.uniform(*moves))
            times.append(t)
            lengths.append(move)
            levels.append(float(rng.uniform(-AMPLITUDE_V, AMPLITUDE_V)))
            t += move + float(rng.uniform(*dwells))
        times, lengths, levels = np.array(times), np.array(lengths), np.array(levels)

        def x(t):
            t = np.asarray(t, dtype=float)
            out = np.full(t.shape, levels[0])
            for start, length, a, b in zip(times, lengths, levels[:-1], levels[1:]):
                out += (b - a) * _quintic((t - start) / length)
            return out
        what = "quintic moves of 40-500 ms" if family == "quintic" else "smoothed steps"
        return x, f"{what} with dwells"
    raise ValueError(f"drive family {family!r}: choose from {DRIVES}")


# ---------------------------------------------------------------------------- effects
def _loguniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def draw_parameters(effect: str, rate: int, rng: np.random.Generator, x: np.ndarray, y_span: float) -> dict:
    """The effect's parameters, drawn from its physical range at this rate."""
    ts = 1.0 / rate
    if effect == "time_delay":
        return {"delay_s": float(rng.uniform(0.4, 5.0) * (1e-3 if rate < 10000 else 2e-4))}
    if effect == "amplifier_bandwidth":
        return {"cutoff_hz": _loguniform(rng, 20.0, 200.0) * (1.0 if rate < 10000 else 8.0)}
    if effect == "actuator_dynamics":
        return {"resonance_hz": _loguniform(rng, 50.0, 300.0) * (1.0 if rate < 10000 else 5.0),
                "damping_ratio": _loguniform(rng, 0.03, 0.3)}
    if effect == "slew_rate_limit":
        return {"slew_v_per_s": float(rng.uniform(0.5, 0.9) * np.max(np.abs(np.diff(x))) / ts)}
    if effect == "rate_dependent_hysteresis":
        return {"rate_gain_s_per_v": _loguniform(rng, 3e-4, 3e-3)}
    if effect == "long_creep":
        return {"time_constant_s": _loguniform(rng, 0.3, 3.0) * (1.0 if rate < 10000 else 0.1),
                "gain": float(rng.choice((-1, 1)) * _loguniform(rng, 3e-3, 2e-2))}
    if effect == "saturation":
        return {"fraction": float(rng.uniform(0.9, 0.98))}
    if effect == "output_drift":
        return {"drift_per_s": float(rng.choice((-1, 1)) * _loguniform(rng, 0.002, 0.02) * y_span
                                     / (30.0 if rate < 10000 else 4.0))}
    if effect == "cross_coupling":
        return {"gain": float(rng.choice((-1, 1)) * _loguniform(rng, 3e-3, 3e-2))}
    if effect == "none":
        return {}
    raise ValueError(f"effect {effect!r}: choose from {EFFECTS}")


def _rest_lfilter(b, a, u: np.ndarray) -> np.ndarray:
    """``scipy.signal.lfilter`` from rest at u[0] (unity DC gain filters)."""
    from scipy import signal
    return signal.lfilter(b, a, u - u[0]) + u[0]


def slew_limited(u: np.ndarray, slew: float, ts: float) -> np.ndarray:
    out = np.empty_like(u)
    last, step = float(u[0]), slew * ts
    for k, v in enumerate(u):
        last += min(max(v - last, -step), step)
        out[k] = last
    return out


def make_cell(effect: str, family: str, rate: int, noise: float, seed: int = 0,
              duration: float | None = None) -> dict:
    """One cell's signals and its truth: ``t, x, y_real, y_sim[, x_y, y_y]`` and ``truth``."""
    from scipy import signal

    from piezo_hysteresis.sim.stage import DEFAULT_AXES, noise_free_output

    key = [seed, EFFECTS.index(effect), DRIVES.index(family), rate, int(round(noise * 1e6))]
    rng = np.random.default_rng(key)
    ts = 1.0 / rate
    duration = DURATION[rate] if duration is None else duration
    n = int(round(duration * rate))
    t = np.arange(n) * ts
    x_of, drive_text = drive_function(family, rate, rng, duration)
    x = x_of(t)
    stage = dataclasses.replace(DEFAULT_AXES["x"], sample_time_s=ts, sensor_noise=0.0)
    y_sim = noise_free_output(stage, x)
    y_span = float(np.ptp(y_sim))
    params = draw_parameters(effect, rate, rng, x, y_span)
    other = {}
    if effect == "time_delay":
        y_real = noise_free_output(stage, x_of(t - params["delay_s"]))
    elif effect == "amplifier_bandwidth":
        b, a = signal.butter(1, params["cutoff_hz"], fs=rate)
        y_real = noise_free_output(stage, _rest_lfilter(b, a, x))
    elif effect == "actuator_dynamics":
        w = 2 * rate * np.tan(np.pi * params["resonance_hz"] / rate)
        b, a = signal.bilinear([w * w], [1.0, 2 * params["damping_ratio"] * w, w * w], fs=rate)
        y_real = _rest_lfilter(b, a, y_sim)
    elif effect == "slew_rate_limit":
        y_real = noise_free_output(stage, slew_limited(x, params["slew_v_per_s"], ts))
    elif effect == "rate_dependent_hysteresis":
        y_real = noise_free_output(dataclasses.replace(stage, rate_gain_s_per_v=params["rate_gain_s_per_v"]), x)
    elif effect == "long_creep":
        a = math.exp(-ts / params["time_constant_s"])
        y_real = y_sim + params["gain"] * (_rest_lfilter([1 - a], [1, -a], y_sim) - y_sim)
    elif effect == "saturation":
        centre = stage.sensor_offset
        level = centre + params.pop("fraction") * float(np.max(y_sim) - centre)
        params["limit"] = level - centre
        y_real = np.minimum(y_sim, level)
    elif effect == "output_drift":
        y_real = y_sim + params["drift_per_s"] * t
    elif effect == "cross_coupling":
        x_y = drive_function("multisine", rate, rng, duration)[0](t + 0.37)
        y_y = noise_free_output(dataclasses.replace(DEFAULT_AXES["y"], sample_time_s=ts, sensor_noise=0.0), x_y)
        y_real = y_sim + params["gain"] * (y_y - y_y.mean())
        other = {"x_y": x_y, "y_y": y_y + noise * rng.standard_normal(n)}
    else:
        y_real = y_sim.copy()
    # What the effect adds beyond a gain and an offset (which any calibration takes): a long
    # creep under a steady drive is mostly a smaller gain.
    basis = np.column_stack([y_sim, np.ones(n)])
    beyond = (y_real - y_sim) - basis @ np.linalg.lstsq(basis, y_real - y_sim, rcond=None)[0]
    effect_rms = float(np.sqrt(np.mean(beyond ** 2)))
    y_clean, y_real = y_real, y_real + noise * rng.standard_normal(n)
    truth = {"effect": effect, "drive": family, "drive_text": drive_text, "rate_hz": rate, "noise_rms": noise,
             "params": params, "effect_rms": effect_rms,
             "ratio_to_noise": effect_rms / noise if noise > 0 else math.inf, "seed": seed, "samples": n}
    return {"t": t, "x": x, "y_real": y_real, "y_sim": y_sim, **other, "truth": truth,
            "y_clean": y_clean}


def write_cell(cell: dict, directory: pathlib.Path) -> tuple[pathlib.Path, pathlib.Path]:
    directory.mkdir(parents=True, exist_ok=True)
    extra = [k for k in ("x_y", "y_y") if k in cell]
    header = ",".join(["t", "x", "y", *extra])
    for name, y in (("real", cell["y_real"]), ("sim", cell["y_sim"])):
        np.savetxt(directory / f"{name}.csv", np.column_stack([cell["t"], cell["x"], y, *(cell[k] for k in extra)]),
                   delimiter=",", header=header, comments="", fmt="%.10g")
    (directory / "truth.json").write_text(json.dumps(cell["truth"], indent=2) + "\n")
    return directory / "real.csv", directory / "sim.csv"


# ---------------------------------------------------------------------------- scoring
def parameter_error(effect: str, truth: dict, found: dict) -> float:
    """The key parameter's error: in samples for a delay, relative otherwise."""
    key = KEY[effect]
    if effect == "time_delay":
        return abs(found[key] - truth[key]) * truth["rate_hz"]
    return abs(found[key] - truth[key]) / abs(truth[key])


def score_cell(truth: dict, report: dict) -> dict:
    """One cell's outcome (see the module's docstring) from its truth and report.json."""
    effect = truth["effect"]
    named = [e["name"] for e in report["effects"]]
    params = {**truth["params"], "rate_hz": truth["rate_hz"]}
    tolerance = TOLERANCE.get(effect, 0.2)
    out = {"effect": effect, "drive": truth["drive"], "rate_hz": truth["rate_hz"], "noise_rms": truth["noise_rms"],
           "ratio": truth["ratio_to_noise"], "named": named, "truth": truth["params"], "found": None, "error": None}
    trials = {c["name"]: c for c in report.get("candidates", [])}
    if effect == "none":
        out["outcome"] = "right" if not named else "false_alarm"
        return out
    mine = trials.get(effect, {})
    if named and named[0] == effect or effect in named:
        found = next(e for e in report["effects"] if e["name"] == effect)["params"]
        out["found"], out["error"] = found, parameter_error(effect, params, found)
        ok = out["error"] <= tolerance
        out["outcome"] = ("right" if ok else "param_off") if len(named) == 1 else ("extra" if ok else "param_off")
        return out
    listed = [q for e in report["effects"] for q in e.get("equivalent", []) if q["name"] == effect]
    if listed:
        out["found"], out["error"] = listed[0]["params"], parameter_error(effect, params, listed[0]["params"])
        out["outcome"] = "tied" if out["error"] <= tolerance else "tied_param_off"
        return out
    if "bound" in mine.get("reason", ""):
        out["outcome"] = "bound"
    else:
        out["outcome"] = "missed" if not named else "wrong"
    out["found"], out["reason"] = mine.get("params"), mine.get("reason", "")
    return out


GOOD = ("right", "tied")


def summarise(results: list[dict]) -> dict:
    strong = [r for r in results if r["effect"] == "none" or r["ratio"] >= 3.0]
    by_effect = {}
    for r in strong:
        row = by_effect.setdefault(r["effect"], {})
        row[r["outcome"]] = row.get(r["outcome"], 0) + 1
    good = sum(r["outcome"] in GOOD for r in strong)
    return {"cells": len(results), "judged": len(strong), "good": good,
            "good_share": good / len(strong) if strong else float("nan"),
            "bound": sum(r["outcome"] == "bound" for r in strong),
            "extra": sum(r["outcome"] == "extra" for r in strong),
            "false_alarms": sum(r["outcome"] == "false_alarm" for r in strong),
            "weak": len(results) - len(strong), "by_effect": by_effect}


def table_markdown(summary: dict, results: list[dict]) -> str:
    outcomes = ("right", "tied", "extra", "param_off", "tied_param_off", "bound", "wrong", "missed", "false_alarm")
    lines = [f"{summary['good']}/{summary['judged']} cells right or tied with the truth's parameter right "
             f"({100 * summary['good_share']:.0f} %); {summary['weak']} cells below 3 x the noise left out.", "",
             "| effect | " + " | ".join(o.replace("_", " ") for o in outcomes) + " |",
             "|---|" + "---|" * len(outcomes)]
    for effect in EFFECTS:
        row = summary["by_effect"].get(effect)
        if row:
            lines.append(f"| {effect} | " + " | ".join(str(row.get(o, "")) or "·" for o in outcomes) + " |")
    lines += ["", "| effect | drive | rate | noise | ratio | outcome | truth | found | named |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        key = KEY.get(r["effect"])
        truth = f"{r['truth'][key]:.4g}" if key in r["truth"] else "-"
        found = f"{r['found'][key]:.4g}" if r.get("found") and key in r["found"] else "-"
        lines.append(f"| {r['effect']} | {r['drive']} | {r['rate_hz']} | {1e3 * r['noise_rms']:g} mV | "
                     f"{r['ratio']:.1f} | {r['outcome']} | {truth} | {found} | {', '.join(r['named']) or '-'} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- running
def run_cell(args) -> dict:
    effect, family, rate, noise, seed, out = args
    directory = out / f"{effect}-{family}-{rate}-{int(round(noise * 1e3))}mV"
    real, sim = write_cell(make_cell(effect, family, rate, noise, seed), directory / "input")
    truth = json.loads((directory / "input" / "truth.json").read_text())
    report = diagnose(real, sim, axis="x", out=directory / "report", figures=False).to_dict()
    result = score_cell(truth, report)
    result["elapsed_s"] = report["elapsed_s"]
    return result


def cells(effects=EFFECTS, drives=DRIVES, rates=RATES, noise=NOISE) -> list[tuple]:
    return [(e, d, r, s) for e in effects for d in drives for r in rates for s in noise]


def run_matrix(out: pathlib.Path, chosen: list[tuple], seed: int = 0, jobs: int = 2, scheduler=None,
               progress=True) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    work = [(*c, seed, out) for c in chosen]
    results = scale_out.map_in_order(run_cell, work, jobs, scheduler, desc="matrix cells", progress=progress)
    summary = summarise(results)
    (out / "results.json").write_text(json.dumps({"summary": summary, "cells": results}, indent=2, default=float)
                                      + "\n")
    (out / "summary.md").write_text(table_markdown(summary, results))
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="blind_matrix", description=__doc__.splitlines()[0])
    ap.add_argument("--effects", nargs="+", default=list(EFFECTS), choices=EFFECTS, metavar="EFFECT")
    ap.add_argument("--drives", nargs="+", default=list(DRIVES), choices=DRIVES, metavar="DRIVE")
    ap.add_argument("--rates", nargs="+", type=int, default=list(RATES), choices=RATES, metavar="HZ")
    ap.add_argument("--noise", nargs="+", type=float, default=list(NOISE), metavar="RMS",
                    help="sensor noise levels [output unit rms] (default 0.002 0.008)")
    ap.add_argument("--seed", type=int, default=0, help="draws of the parameters and drives (default 0)")
    scale_out.add_arguments(ap)
    ap.add_argument("--out", type=pathlib.Path, required=True)
    args = ap.parse_args(argv)
    scale_out.check_arguments(ap, args)
    s = run_matrix(args.out, cells(args.effects, args.drives, args.rates, args.noise), args.seed, args.jobs,
                   args.scheduler)
    print((args.out / "summary.md").read_text().split("\n\n")[0])
    print(json.dumps({k: v for k, v in s.items() if k != "by_effect"}, indent=2))
    return 0 if s["good_share"] >= 0.95 and not s["false_alarms"] else 1


if __name__ == "__main__":
    sys.exit(main())
