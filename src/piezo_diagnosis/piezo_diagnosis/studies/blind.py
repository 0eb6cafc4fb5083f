# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Prove the diagnosis blind: hidden effects, concealed under noise and parameter mismatch.

    blind --cases 72 --out DIR [--seed 0] [--jobs 2 | --scheduler tcp://host:8786]

For each case the generator draws a hidden effect (or none, or a mixture of two) with
random parameters, applies it to a stage whose nominal parameters are a few per cent off
the simulator's, and writes ``real.csv`` and ``sim.csv`` (the simulator's response to the
same drive) and, apart, ``truth.json``. The diagnosis sees only the two CSV files; the
scorer then compares its ``report.json`` with the truth.

Concealment: every case records two axes (x diagnosed, y beside it, so the columns give
nothing away); effect parameters are drawn from physically plausible ranges, the sensor
noise from one range for all cases, and a draw is kept only if the effect's RMS
contribution is between 0.5 and 12 times the noise RMS and below the error of the
nominal model that is a few per cent off.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys
import zlib

import numpy as np

from piezo_hysteresis import physics
from piezo_hysteresis.runtime.trajectory import PickAndPlace
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant, noise_free_output

from .. import scale_out
from ..api import diagnose
from .blind_scores import (EFFECTS, KEY_PARAM, SAMPLE_TIME, acceptance, parameter_ok, score,  # noqa: F401
                           summarise, summary_markdown)
from .figures import blind_figure

NOMINAL_FIELDS = ("stroke_um", "hysteresis_weight", "hysteresis_decay_v", "asymmetry", "stiffening", "creep_weight")
#: The study's cases in turn, by name: the nine effects, two cases without effect, one mixture.
CATEGORIES = EFFECTS + ("none", "none", "mixture")
RATIO_RANGE = (0.5, 12.0)
#: The relative error of each nominal parameter of the true stage against the simulation's.
MISMATCH = (0.02, 0.05)


def _loguniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def draw_effect(name: str, rng, max_rate: float, y_peak: float) -> dict:
    """Stage fields of one effect with random, physically plausible parameters."""
    sign = 1.0 if rng.random() < 0.5 else -1.0
    if name == "time_delay":
        return {"delay_s": rng.uniform(0.5, 3.0) * SAMPLE_TIME}
    if name == "amplifier_bandwidth":
        return {"amplifier_cutoff_hz": _loguniform(rng, 50.0, 300.0)}
    if name == "actuator_dynamics":
        return {"resonance_hz": _loguniform(rng, 80.0, 400.0), "damping_ratio": _loguniform(rng, 0.05, 0.8)}
    if name == "rate_dependent_hysteresis":
        return {"rate_gain_s_per_v": _loguniform(rng, 3e-4, 3e-3)}
    if name == "slew_rate_limit":
        return {"slew_v_per_s": rng.uniform(0.85, 0.99) * max_rate}
    if name == "output_drift":
        return {"drift_per_s": sign * _loguniform(rng, 2e-4, 2e-3)}
    if name == "long_creep":
        return {"long_creep_time_constant_s": _loguniform(rng, 0.2, 3.0),
                "long_creep_gain": _loguniform(rng, 1e-3, 1e-2)}
    if name == "saturation":
        return {"saturation_limit": rng.uniform(0.985, 0.999) * y_peak}
    if name == "cross_coupling":
        return {"coupling_gain": sign * _loguniform(rng, 3e-4, 3e-3), "coupling_axis": "y"}
    raise ValueError(name)


#: Effects whose size is a limit just below the drive's fastest rate or the largest output:
#: their contribution changes by decades within a few per cent of the limit, so the limit is
#: solved for a drawn concealment ratio (bisection) instead of drawn and rejected.
LIMITS = {"slew_rate_limit": "slew_v_per_s", "saturation": "saturation_limit"}


def _limit_for_ratio(name: str, contribution, target_rms: float, peak: float) -> dict:
    """The limit (a fraction 0.5-0.9999 of ``peak``) whose contribution is ``target_rms``."""
    field = LIMITS[name]
    lo, hi = 0.5, 0.9999                     # contribution falls as the limit rises
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        if contribution({field: mid * peak}) > target_rms:
            lo = mid
        else:
            hi = mid
    return {field: 0.5 * (lo + hi) * peak}


def drive(rng, n: int, balanced: bool = False) -> np.ndarray:
    """A random pick-and-place drive [V]; ``balanced``: redrawn until its fastest move in the
    training part (first 65 %) and in the held-out part differ by less than 3 %, so that a
    rate limit acts on both (applied to every case alike, it tells nothing about the effect).
    """
    split = int(0.65 * n)
    for _ in range(1000):
        states = np.sort(rng.uniform(-6.5, 6.5, size=int(rng.integers(5, 9))))
        x = PickAndPlace(final_states=tuple(states), move_time=(0.05, 0.8), dwell_time=(0.1, 1.5),
                         seed=int(rng.integers(2**31))).generate(n)
        rate = np.abs(np.diff(x, prepend=0.0))
        if not balanced or abs(rate[:split].max() / rate[split:].max() - 1) < 0.03:
            return x
    return x


def case_key(index: int) -> tuple[str, int]:
    """The study's case ``index`` by name: (its category, which case of that category it is)."""
    category = CATEGORIES[index % len(CATEGORIES)]
    return category, sum(CATEGORIES[i % len(CATEGORIES)] == category for i in range(index))


def make_case(category: str, k: int, seed: int, duration: float = 30.0, simulator: str = "own",
              mismatch: tuple[float, float] = MISMATCH, index: int | None = None) -> dict:
    """Draw case ``k`` of ``category`` (an effect's name, "none" or "mixture") in study ``seed``;
    returns the signals and the truth. The draw depends on the name, ``k`` and ``seed`` alone
    (``index``: the case's place in a study, for its tables).

    ``simulator``: "own" -- the simulation is the project's stage with its nominal parameters
    ``mismatch`` (a range of relative errors, each field's drawn in it with a random sign) off;
    "other" -- a Bouc-Wen actuator (another hysteresis family, generators.py) fitted by least
    squares to the true stage's response without the effect, noise-free: it differs from the
    recording by far more than the effect. ``simulate(x)`` of the result
    gives the same stage and simulation under another drive (the multi-experiment study).
    """
    if category not in CATEGORIES:
        raise ValueError(f"category {category!r}: choose among {', '.join(dict.fromkeys(CATEGORIES))}")
    name_code = zlib.crc32(category.encode())
    rng = np.random.default_rng([seed, name_code, k])
    label = f"{category} case {k}"
    if category == "mixture":
        names = [str(v) for v in rng.choice(EFFECTS, size=2, replace=False)]
    elif category == "none":
        names = []
    else:
        names = [category]
    n = int(round(duration / SAMPLE_TIME))
    x, x_other = drive(rng, n, balanced=True), drive(rng, n)
    noise = _loguniform(rng, 2e-3, 8e-3)
    base = dataclasses.replace(DEFAULT_AXES["x"], sensor_noise=noise)
    other = dataclasses.replace(DEFAULT_AXES["y"], sensor_noise=noise)
    off = {f: getattr(base, f) * (1 + rng.choice([-1, 1]) * rng.uniform(*mismatch)) for f in NOMINAL_FIELDS}
    true = dataclasses.replace(base, **off, sensor_offset=rng.uniform(-5e-3, 5e-3))
    other_true = dataclasses.replace(other, **{f: getattr(other, f) * (1 + rng.uniform(-0.05, 0.05))
                                               for f in NOMINAL_FIELDS})
    other_plant = AxisPlant(dataclasses.replace(other_true, seed=int(rng.integers(2**31))))
    y_other_um = other_plant.displacement_um(x_other)
    y_other = other_plant.sensor(y_other_um)

    y_true0 = noise_free_output(true, x)
    y_sim0 = noise_free_output(base, x)
    nominal_error = float(np.sqrt(np.mean((y_true0 - y_sim0) ** 2)))
    # Slew and saturation limits are drawn below the fastest move and the largest output of
    # both the training part (the first 65 %) and the held-out part, so that the effect is in
    # the data the diagnosis fits as well as in the part it predicts.
    split = int(0.65 * n)
    rate = np.abs(np.diff(x, prepend=0.0)) / SAMPLE_TIME
    max_rate = float(min(rate[:split].max(), rate[split:].max()))
    y_abs = np.abs(y_true0 - true.sensor_offset)
    y_peak = float(min(y_abs[:split].max(), y_abs[split:].max()))
    fields, contributions = {}, {}
    for attempt in range(60):
        if category == "mixture" and attempt and attempt % 15 == 0:
            names = [str(v) for v in rng.choice(EFFECTS, size=2, replace=False)]   # this pair hardly hides: another
        fields, contributions = {}, {}
        for name in names:
            def contribution(f):
                alone = noise_free_output(dataclasses.replace(true, **f), x, coupled_um=y_other_um)
                return float(np.sqrt(np.mean((alone - y_true0) ** 2)))
            if name in LIMITS:
                f = _limit_for_ratio(name, contribution, _loguniform(rng, 0.7, 10.0) * noise,
                                     max_rate if name == "slew_rate_limit" else y_peak)
            else:
                f = draw_effect(name, rng, max_rate, y_peak)
            contributions[name] = contribution(f)
            fields.update(f)
        ratios = [c / noise for c in contributions.values()]
        if all(RATIO_RANGE[0] <= r <= RATIO_RANGE[1] for r in ratios) and \
                all(c < nominal_error for c in contributions.values()):
            break
    else:
        raise RuntimeError(f"{label}: no concealed draw of {names} in 60 attempts")
    real_params = dataclasses.replace(true, **fields, seed=int(rng.integers(2**31)))
    plant = AxisPlant(real_params)
    y_real = plant.sensor(plant.displacement_um(x, y_other_um))
    sim_plant = AxisPlant(dataclasses.replace(base, seed=int(rng.integers(2**31))))
    y_sim = sim_plant.sensor(sim_plant.displacement_um(x))
    sim_error = bouc_wen = None
    if simulator == "other":
        from piezo_hysteresis.sim.bouc_wen import fit_bouc_wen
        bouc_wen = fit_bouc_wen(x, y_true0, SAMPLE_TIME)
        y_sim = bouc_wen.response(x, SAMPLE_TIME)
        sim_error = float(np.sqrt(np.mean((y_sim - y_true0) ** 2)))
    elif simulator != "own":
        raise ValueError(f"simulator {simulator!r}: choose own or other")
    order = sorted(names, key=lambda nm: -contributions[nm])
    truth = {
        "index": index, "case": k, "seed": seed, "category": category, "effects": order,
        "params": {nm: {key: float(getattr(real_params, field)) for key, field in physics.get(nm).stage_fields.items()}
                   for nm in order},
        "effect_rms": {nm: contributions[nm] for nm in order},
        "ratio_to_noise": {nm: contributions[nm] / noise for nm in order},
        "noise_rms": noise, "nominal_error_rms": nominal_error, "simulator": simulator,
        "sim_error_rms": sim_error,
        "nominal_mismatch": {k: v / getattr(base, k) - 1 for k, v in off.items()},
    }
    t = np.arange(n) * SAMPLE_TIME

    def simulate(x_next: np.ndarray) -> dict:
        """The same stage and the same simulation under another drive (a second experiment):
        fresh sensor noise, the other axis under a drive of its own.
        """
        more = np.random.default_rng([seed, name_code, k, 1])
        x_next = np.asarray(x_next, dtype=np.float64)
        x_other_next = drive(more, x_next.shape[0])
        other_next = AxisPlant(dataclasses.replace(other_true, seed=int(more.integers(2**31))))
        other_um = other_next.displacement_um(x_other_next)
        real_next = AxisPlant(dataclasses.replace(real_params, seed=int(more.integers(2**31))))
        if bouc_wen is not None:
            y_sim_next = bouc_wen.response(x_next, SAMPLE_TIME)
        else:
            sim_next = AxisPlant(dataclasses.replace(base, seed=int(more.integers(2**31))))
            y_sim_next = sim_next.sensor(sim_next.displacement_um(x_next))
        return {"t": np.arange(x_next.shape[0]) * SAMPLE_TIME, "x": x_next,
                "y_real": real_next.sensor(real_next.displacement_um(x_next, other_um)), "y_sim": y_sim_next,
                "x_other": x_other_next, "y_other": other_next.sensor(other_um), "truth": truth}

    return {"t": t, "x": x, "y_real": y_real, "y_sim": y_sim, "x_other": x_other, "y_other": y_other,
            "truth": truth, "simulate": simulate}


def write_case(case: dict, directory: pathlib.Path) -> tuple[pathlib.Path, pathlib.Path]:
    directory.mkdir(parents=True, exist_ok=True)
    header = "t,x,y,x_y,y_y"
    real, sim = directory / "real.csv", directory / "sim.csv"
    np.savetxt(real, np.column_stack([case["t"], case["x"], case["y_real"], case["x_other"], case["y_other"]]),
               delimiter=",", header=header, comments="", fmt="%.9g")
    # The other axis has no hidden effect: its recording is the same in both files.
    np.savetxt(sim, np.column_stack([case["t"], case["x"], case["y_sim"], case["x_other"], case["y_other"]]),
               delimiter=",", header=header, comments="", fmt="%.9g")
    (directory / "truth.json").write_text(json.dumps(case["truth"], indent=2) + "\n")
    return real, sim


def run_case(args) -> dict:
    index, seed, out, duration, simulator, mismatch = args
    category, k = case_key(index)
    directory = out / f"case_{index:03d}_{category}_{k}"
    try:
        case = make_case(category, k, seed, duration, simulator, mismatch, index=index)
    except RuntimeError as exc:          # no concealed draw: counted, not hidden
        return {"index": index, "generator_failed": str(exc)}
    real, sim = write_case(case, directory / "input")
    truth = json.loads((directory / "input" / "truth.json").read_text())
    # The tool sees only the two CSV files.
    report = diagnose(real, sim, axis="x", out=directory / "report", figures=False).to_dict()
    result = score(truth, report)
    result["elapsed_s"] = report["elapsed_s"]
    result["truth"] = truth
    result["report_effects"] = report["effects"]
    return result


def run_study(out: pathlib.Path, cases, seed: int = 0, duration: float = 30.0, jobs: int = 2, progress=True,
              simulator: str = "own", scheduler: str | None = None, mismatch: tuple[float, float] = MISMATCH) -> dict:
    """Generate, diagnose and score the cases on ``jobs`` local Dask workers (0: in this process) or
    on the cluster at ``scheduler``; writes ``out/results.json`` and ``out/summary.md``.
    """
    out.mkdir(parents=True, exist_ok=True)
    work = [(i, seed, out, duration, simulator, tuple(mismatch)) for i in cases]
    results = scale_out.map_in_order(run_case, work, jobs, scheduler, desc="blind cases", progress=progress)
    failed = [r for r in results if "generator_failed" in r]
    results = [r for r in results if "generator_failed" not in r]
    summary = summarise(results)
    summary["generator_failed"] = [r["generator_failed"] for r in failed]
    summary["failures"] = acceptance(summary)
    (out / "results.json").write_text(json.dumps({"summary": summary, "cases": results}, indent=2, default=float)
                                      + "\n")
    (out / "summary.md").write_text(summary_markdown(summary, results))
    blind_figure(summary, results, out / "fig_study.png",
                 f"blind study, {'another simulator' if simulator == 'other' else 'own stage family'}: "
                 f"{len(results)} cases, seed {seed}")
    return summary


def _range(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give two numbers LO,HI") from None
    if not 0 <= lo <= hi < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: need 0 <= LO <= HI < 1")
    return lo, hi


def study_arguments(prog: str, description: str) -> argparse.ArgumentParser:
    """The options of a generated study (``blind``, ``blind_multi``)."""
    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("--cases", type=int, default=72)
    ap.add_argument("--first", type=int, default=0, help="first case index")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per recording (default 30)")
    scale_out.add_arguments(ap)
    ap.add_argument("--simulator", default="own", choices=("own", "other"),
                    help="own: the stage a few per cent off; other: a Bouc-Wen actuator fitted to the same drive")
    ap.add_argument("--mismatch", type=_range, default=MISMATCH, metavar="LO,HI",
                    help="relative error of each nominal stage parameter against the simulation's "
                         f"(default {MISMATCH[0]:g},{MISMATCH[1]:g}; an imperfect simulation: 0.05,0.3)")
    ap.add_argument("--out", type=pathlib.Path, required=True)
    return ap


def main(argv=None) -> int:
    ap = study_arguments("blind", __doc__.splitlines()[0])
    args = ap.parse_args(argv)
    scale_out.check_arguments(ap, args)
    s = run_study(args.out, range(args.first, args.first + args.cases), args.seed, args.duration, args.jobs,
                  simulator=args.simulator, scheduler=args.scheduler, mismatch=args.mismatch)
    print(json.dumps({k: v for k, v in s.items() if k != "confusion"}, indent=2))
    return 1 if s["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
