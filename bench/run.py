#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`make bench`: benchmarks of the compensator, identifier, QP solvers, offline runner and ROS loop.

Every figure that matters is reported with min / median / max over repeats and, where a
baseline exists, as a ratio against it measured side by side in the same run (these
machines are noisy). Paper-sized model: 11 play, 11 inverse-superposition operators,
creep on 11 thresholds with 6 eigenvalues. Writes bench/results.json and BENCHMARKS.md.
Usage (inside `source env.sh`): python bench/run.py [--quick] [--skip-ros]
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import platform
import statistics
import sys
import tempfile
import time
from unittest import mock

import numpy as np
from workloads import identified_weights, identifier_databases

from piezo_experiments.closed_loop import run_closed_loop
from piezo_experiments.experiment import CONFIGS, default_structure, run_paper, trajectory
from piezo_hysteresis import RecursiveIdentifier
from piezo_hysteresis.identification.constraints import kuhnen_constraints
from piezo_hysteresis.identification.qp import WarmStartedQP
from piezo_hysteresis.identification.regressor import database_matrices
from piezo_hysteresis.model.operators import creep_step, play_step, superposition_operators
from piezo_hysteresis.model.transform import invert_play_parameters
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.runtime.handover import HandoverWriter
from piezo_hysteresis.sim.stage import Stage
from piezo_ros.node_support import EXECUTOR_VARIABLE

HERE = pathlib.Path(__file__).resolve().parent
#: Issue 17's bounds: the identifier's step at N_k = 4000, N_t = 7 [ms]; the diagnosis of a 60 s,
#: 1 kHz recording [s].
IDENTIFIER_STEP_MS = 3.0
DIAGNOSIS_60S_S = 15.0
DIAGNOSIS_1E5_S = 60.0    # [s] for 10^5 samples
JOINT_3X60S_S = 45.0      # [s] issue 28: three 60 s, 1 kHz recordings diagnosed together


def spread(values):
    values = list(values)
    return {"min": min(values), "median": statistics.median(values), "max": max(values), "n": len(values)}


def machine():
    cpu = next((line.split(":", 1)[1].strip() for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "date": datetime.date.today().isoformat(), "command": "make bench",
            "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "unset")}


# ------------------------------------------------------------------ 1. compensator step
class NaiveInverse:
    """Eq. 6 written straight from the paper: inverse play states kept as such, every operator
    evaluated with numpy per sample, no precomputed matrices (the baseline).
    """

    def __init__(self, weights):
        s = weights.structure
        self.s, self.w = s, weights
        self.w_inv, self.r_inv = invert_play_parameters(weights.play, s.play_thresholds)
        self.q = np.zeros(s.n_play)
        self.creep = np.zeros((s.n_creep, s.n_eigenvalues))

    def step(self, y_d):
        s, w = self.s, self.w
        sup = np.array([y_d - r if r == 0 else (max(y_d - r, 0.0) if r > 0 else min(y_d - r, 0.0))
                        for r in s.superposition_thresholds])
        creep = np.mean(self.creep, axis=1)
        v = float(np.dot(w.superposition, sup) - np.dot(w.creep, creep))
        self.q = np.maximum(v - self.r_inv, np.minimum(v + self.r_inv, self.q))
        x = float(np.dot(self.w_inv, self.q))
        u = x - self.creep
        self.creep = self.creep + s.creep_gains[None, :] * np.maximum(
            u - s.creep_thresholds[:, None], np.minimum(u + s.creep_thresholds[:, None], 0.0))
        return x


def compiled_c_step(tmp: pathlib.Path):
    """bench/inverse_step.c built with gcc -O3 -march=native (the limit row); None without a compiler."""
    import ctypes
    import shutil
    import subprocess
    if shutil.which("gcc") is None:
        return None
    lib = tmp / "inverse_step.so"
    subprocess.run(["gcc", "-O3", "-march=native", "-shared", "-fPIC", "-o", str(lib), str(HERE / "inverse_step.c"),
                    "-lm"], check=True)
    fn = ctypes.CDLL(str(lib)).inverse_steps
    fn.restype = None
    return fn


def bench_c_step(fn, weights, y_d, n_samples):
    """µs per sample of the C recursion over the whole signal, and its largest difference from ours."""
    import ctypes
    from piezo_hysteresis.model.inverse import InverseModel
    inv = InverseModel(weights, x_limits=(-7.5, 7.5))
    z = np.ascontiguousarray(inv.superposed(y_d[:n_samples]))
    q, creep = inv._q.copy(), inv._creep.copy()
    dbl = ctypes.POINTER(ctypes.c_double)
    arr = lambda a: np.ascontiguousarray(a, dtype=np.float64).ctypes.data_as(dbl)   # noqa: E731
    keep = [np.ascontiguousarray(a, dtype=np.float64) for a in
            (inv._w_inv, inv._r_inv, inv._w_creep, inv._t_matrix, weights.structure.play_thresholds,
             inv._creep_r, inv._creep_g)]
    x = np.empty(n_samples)
    last = ctypes.c_double(inv.last_command)
    t0 = time.perf_counter_ns()
    fn(ctypes.c_int(n_samples), arr(z), ctypes.c_int(q.size), arr(q), ctypes.c_int(creep.size), arr(creep),
       *(arr(a) for a in keep), ctypes.c_double(inv._x_c), ctypes.c_double(-7.5), ctypes.c_double(7.5),
       ctypes.c_double(np.inf), ctypes.byref(last), arr(x))
    per_sample = (time.perf_counter_ns() - t0) / n_samples / 1e3
    ours, _, _ = InverseModel(weights, x_limits=(-7.5, 7.5)).command_chunk(y_d[:n_samples])
    return per_sample, float(np.max(np.abs(ours - x)))


def bench_compensator(weights, repeats, n_samples):
    y_d = trajectory("B", 1, n_samples / 1000.0)
    out = {"ours_us": [], "ours_p99_us": [], "baseline_us": [], "ratio": [], "handover_us_per_chunk": [],
           "handover_vs_chunk": [], "c_us": [], "ours_vs_c": []}
    with tempfile.TemporaryDirectory() as tmp:
        c_step = compiled_c_step(pathlib.Path(tmp))
        writer = HandoverWriter(pathlib.Path(tmp) / "x.handover", weights.structure, "x")
        c_difference = None
        for _ in range(repeats):
            _bench_compensator_once(weights, y_d, n_samples, writer, out)
            if c_step is not None:
                c_us, c_difference = bench_c_step(c_step, weights, y_d, n_samples)
                out["c_us"].append(c_us)
                out["ours_vs_c"].append(out["ours_us"][-1] / c_us)
        writer.close()
    return ({k: spread(v) for k, v in out.items() if v} | {"target_us": 2.0, "target_vs_c": 10.0}
            | ({"c_max_difference": c_difference} if c_difference is not None else {}))


def _bench_compensator_once(weights, y_d, n_samples, writer, out):
    comp = FeedforwardCompensator(weights.structure, 4 / 3, (-7.5, 7.5), 1000)
    comp.offer_weights(weights)
    per_chunk, handover = [], []
    for k in range(0, n_samples, 10):            # the node's code path: chunks of 10 samples
        t0 = time.perf_counter_ns()
        comp.command(y_d[k:k + 10])
        t1 = time.perf_counter_ns()
        # What the node adds after publishing each chunk (the restart handover record).
        writer.write(comp.next_sample_index, comp.last_command, comp.peek_state(), comp.weights_in_effect, 0)
        handover.append((time.perf_counter_ns() - t1) / 1e3)
        per_chunk.append((t1 - t0) / 10 / 1e3)
    naive = NaiveInverse(weights)
    t0 = time.perf_counter_ns()
    for v in y_d[:n_samples].tolist():
        naive.step(v)
    base = (time.perf_counter_ns() - t0) / n_samples / 1e3
    ours = float(np.mean(per_chunk))
    out["ours_us"].append(ours)
    out["ours_p99_us"].append(float(np.percentile(per_chunk, 99)))
    out["baseline_us"].append(base)
    out["ratio"].append(ours / base)
    out["handover_us_per_chunk"].append(float(np.mean(handover)))
    out["handover_vs_chunk"].append(float(np.mean(handover)) / (10 * ours))


# ------------------------------------------------------------- 2. regressor and A_i
def regressor_loop(structure, x, y):
    """Per-sample baseline: play and creep stepped sample by sample, A accumulated by outer products."""
    p = np.zeros(structure.n_play)
    c = np.zeros((structure.n_creep, structure.n_eigenvalues))
    A = np.zeros((structure.n_parameters, structure.n_parameters))
    for xk, yk in zip(x.tolist(), y.tolist()):
        creep_now = c.mean(axis=1)
        p = play_step(xk, p, structure.play_thresholds)
        phi = np.concatenate([p[1:], -superposition_operators(yk, structure.superposition_thresholds), creep_now])
        A += np.outer(phi, phi)
        c = creep_step(xk, c, structure.creep_thresholds, structure.creep_gains)
    return A


def bench_regressor(structure, repeats):
    out = {}
    rng = np.random.default_rng(0)
    for n_k in (1000, 4000):
        x = np.cumsum(rng.normal(0, 0.05, n_k)).clip(-2.7, 2.7)
        y = 1.2 * x
        ours, base = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            database_matrices(structure, x, y)
            ours.append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            regressor_loop(structure, x, y)
            base.append((time.perf_counter() - t0) * 1e3)
        out[f"Nk{n_k}"] = {"ours_ms": spread(ours), "per_sample_loop_ms": spread(base),
                           "ratio": spread(o / b for o, b in zip(ours, base)),
                           "target_ms": 10.0 if n_k == 4000 else None}
    return out


# ------------------------------------------------------------------------ 3. QP solvers
def recorded_qps(structure, n_k, seconds=40.0):
    """(H, g) of every solve of a set B run with N_t = 7, as the identifier built them."""
    problems = []
    original = WarmStartedQP.solve

    def spy(self, H, g, reference=None):
        problems.append((H.copy(), g.copy()))
        return original(self, H, g, reference)

    WarmStartedQP.solve = spy
    try:
        run_closed_loop(trajectory("B", 2, seconds), Stage(seed=2)["x"],
                        FeedforwardCompensator(structure, 4 / 3, (-7.5, 7.5), n_k, 1e-3),
                        RecursiveIdentifier(structure, 7))
    finally:
        WarmStartedQP.solve = original
    return problems


def bench_qp(structure, problems):
    import warnings

    import qpsolvers
    warnings.filterwarnings("ignore", module="qpsolvers")
    C, lower = kuhnen_constraints(structure, 1e-3)

    def violation(x):
        return float(max(0.0, np.max(lower - C @ x))) if x is not None else None

    results = {}
    warm = WarmStartedQP(C, lower)
    times, viol = [], []
    for H, g in problems:
        sol = warm.solve(H, g)
        times.append(sol.solve_time * 1e3)
        viol.append(violation(sol.x))
    results["proxqp_warm"] = {"ms": spread(times), "max_violation": max(v for v in viol if v is not None),
                              "failed": sum(v is None for v in viol)}
    times, viol = [], []
    for H, g in problems:
        sol = WarmStartedQP(C, lower).solve(H, g)
        times.append(sol.solve_time * 1e3)
        viol.append(violation(sol.x))
    results["proxqp_cold"] = {"ms": spread(times), "max_violation": max(v for v in viol if v is not None),
                              "failed": sum(v is None for v in viol)}
    for solver in sorted(set(qpsolvers.available_solvers)):
        times, viol, failed, reason = [], [], 0, ""
        for H, g in problems:
            t0 = time.perf_counter()
            try:
                x = qpsolvers.solve_qp(H, g, G=-C, h=-lower, solver=solver)
            except Exception as exc:
                x, reason = None, reason or f"{type(exc).__name__}: {exc}"[:120]
            times.append((time.perf_counter() - t0) * 1e3)
            if x is None:
                failed += 1
            viol.append(violation(x))
        good = [v for v in viol if v is not None]
        results[f"qpsolvers_{solver}"] = {"ms": spread(times), "max_violation": max(good) if good else None,
                                          "failed": failed,
                                          "reason": reason or ("returned no solution" if failed else "")}
    base = results["proxqp_cold"]["ms"]["median"]
    for r in results.values():
        r["median_vs_proxqp_cold"] = r["ms"]["median"] / base
    return results


def bench_identifier_step(structure, repeats):
    ident = RecursiveIdentifier(structure, 7)
    times = []
    for i, (x, y) in enumerate(identifier_databases(repeats + 7)):
        t0 = time.perf_counter()
        ident.add_database(x, y, i * 4000)
        if i >= 7:
            times.append((time.perf_counter() - t0) * 1e3)
    return {"Nk4000_Nt7_ms": spread(times), "target_ms": IDENTIFIER_STEP_MS}


# ------------------------------------------------------------------- 5. offline speed
def bench_offline(repeats, duration):
    ratios = []
    for _ in range(repeats):
        out = pathlib.Path("/tmp/piezo-bench-paper")
        t0 = time.perf_counter()
        run_paper(out, duration, seed=0)
        wall = time.perf_counter() - t0
        simulated = duration * 2 * len(CONFIGS)
        ratios.append(simulated / wall)
    return {"simulated_per_wall": spread(ratios), "configurations": 2 * len(CONFIGS), "duration_s": duration,
            "target": 50.0}


# ------------------------------------------------------------------------- 6. diagnosis
def _diagnose_case(name: str, index: int, seed: int, duration: float) -> dict:
    """One blind case of ``duration`` s at 1 kHz through `diagnose` (2 processes, figures):
    what was hidden, what was named, the wall time.
    """
    from piezo_diagnosis import diagnose
    from piezo_diagnosis.studies.blind import case_key, make_case, write_case
    d = pathlib.Path(f"/tmp/piezo-bench-diagnosis/{name}")
    case = make_case(*case_key(index), seed=seed, duration=duration, index=index)
    real, sim = write_case(case, d / "input")
    t0 = time.perf_counter()
    report = diagnose(real, sim, out=d / "report", jobs=2)
    return {"hidden": case["truth"]["effects"], "named": [e["name"] for e in report.effects],
            "wall_s": time.perf_counter() - t0}


def bench_diagnosis(repeats, duration=60.0):
    """Wall time of `diagnose` (2 processes, figures included) on 60 s, 1 kHz blind cases
    (a study seed of their own), on one of 10^5 samples (issue 17's second bound), and of
    three 60 s recordings diagnosed together (issue 28's bound).
    """
    per_case = [_diagnose_case(f"case_{index}", index, 900, duration) for index in range(repeats)]
    long_case = {**_diagnose_case("case_long", 0, 901, 100.0), "samples": 100_000, "target_s": DIAGNOSIS_1E5_S}
    return {"wall_s": spread(c["wall_s"] for c in per_case), "duration_s": duration, "samples": int(duration * 1000),
            "cases": per_case, "target_s": DIAGNOSIS_60S_S, "long_case": long_case, "joint": bench_joint(duration)}


def bench_joint(duration=60.0):
    """Three recordings of one stage hiding a 3 ms delay (sines at 1, 5 and 20 Hz, ``duration``
    s each at 1 kHz) diagnosed together, 2 processes as `diagnose` defaults to.
    """
    from piezo_diagnosis import diagnose_jointly
    from piezo_hysteresis.physics import processors as effects
    from piezo_hysteresis.sim.stage import DEFAULT_AXES, noise_free_output
    pairs = []
    for i, f in enumerate((1.0, 5.0, 20.0)):
        rng = np.random.default_rng(i)
        t = np.arange(int(duration * 1000)) / 1000.0
        x = 6.0 * np.sin(2 * np.pi * f * t) * np.clip(t * f / 3, 0, 1)
        real = noise_free_output(DEFAULT_AXES["x"], effects.TimeDelay(0.003, 1e-3)(x))
        real = real + 3e-3 * rng.standard_normal(t.size)
        pairs.append(({"t": t, "x": x, "y": real}, {"t": t, "x": x, "y": noise_free_output(DEFAULT_AXES["x"], x)}))
    t0 = time.perf_counter()
    report = diagnose_jointly([a for a, _ in pairs], [b for _, b in pairs], jobs=2).to_dict()
    return {"wall_s": time.perf_counter() - t0, "recordings": 3, "duration_s": duration, "target_s": JOINT_3X60S_S,
            "named": {e["name"]: e["params"] for e in report["effects"]}}


# ------------------------------------------------------------------------- 4. ROS loop
#: Rate factors tried in turn until one loses a sample (100 is the planner's upper bound).
ROS_RATES = (2, 5, 10, 20, 50, 100)
#: Simulated length of each rate run: three times the streams' history (qos.STREAM_DEPTH
#: chunks = 10 s), so a backlog that outgrows the history would lose samples and show here.
ROS_RATE_SECONDS = 30.0


def bench_ros(seconds, rates):
    sys.path.insert(0, str(HERE))
    from chunk_size import measure  # noqa: E402  (bench helper)
    results = {"real_time": measure(seconds, chunk=10, rate_factor=1.0)}
    with mock.patch.dict(os.environ, {EXECUTOR_VARIABLE: "events"}):     # the same run on the EventsExecutor
        results["real_time_events"] = measure(seconds, chunk=10, rate_factor=1.0)
    highest = None
    for rate in rates:
        r = measure(ROS_RATE_SECONDS, chunk=10, rate_factor=rate)
        results[f"rate_{rate:g}"] = r
        if r["missing"] == 0 and r["rc"] == 0:
            highest = rate
        else:
            break
    results["highest_lossless_rate_factor"] = highest
    from node_profile import measure as profile_nodes  # noqa: E402  (bench helper)
    results["node_profile"] = profile_nodes(5.0)
    return results


def run_profiles(structure):
    sys.path.insert(0, str(HERE))
    import hotspots  # noqa: E402  (bench helper)
    out = HERE.parent / "out" / "profile"
    out.mkdir(parents=True, exist_ok=True)
    return {name: hotspots.profile(name, structure, out) for name in hotspots.WORKLOADS}


def _met(ok) -> str:
    return "not measured" if ok is None else ("**met**" if ok else "not met")


def issue17_targets(results) -> list[str]:
    """The targets of issue 17, each beside what this run measured."""
    rows = []
    c = results.get("compensator")
    if c:
        us = c["ours_us"]["median"]
        rows.append(("Γ⁻¹ per sample, node code path", f"{us:.2f} µs", "≤ 2 µs", us <= 2.0))
        if "ours_vs_c" in c:
            vs = c["ours_vs_c"]["median"]
            rows.append(("Γ⁻¹ as a multiple of the compiled C step", f"{vs:.1f}x", "≤ 10x", vs <= 10.0))
    ten = (results.get("ten_khz") or {}).get("rows", [])
    one_khz = [r for r in ten if r["sample_time"] == 1e-3 and r["rc"] == 0 and r["missing"] == 0]
    for key, executor in (("real_time_events", "events"), ("real_time", "single")):    # item 4: chunks of 10
        run = (results.get("ros") or {}).get(key)
        if run and run["rc"] == 0 and run["missing"] == 0:
            one_khz.insert(0, {**run, "executor": executor,
                               "cpu_summed": float(np.nansum(list(run["cpu"].values())))})
    one_khz += [r for r in (results.get("composed") or {}).get("rows", []) if r["composed"] and r["rc"] == 0
                and r["missing"] == 0]
    if one_khz:
        best = min(one_khz, key=lambda r: r["cpu_summed"])
        rows.append(("1 kHz loop, CPU summed over the processes",
                     ", ".join(f"{r['cpu_summed']:.1f} % (chunks of {r['chunk']}"
                               + (", EventsExecutor" if r.get("executor") == "events" else "")
                               + (", composed" if r.get("composed") else "") + ")"
                               for r in one_khz), "≤ 20 %", best["cpu_summed"] <= 20.0))
    if "offline" in results:
        o = results["offline"]["simulated_per_wall"]["median"]
        rows.append(("offline runs, simulated s per wall s", f"{o:.0f}x", "≥ 50x", o >= 50.0))
    for r in (r for r in ten if r["sample_time"] == 1e-4):
        p99 = r["desired_to_command"][1]
        rows.append((f"10 kHz loop, chunks of {r['chunk']}, {r['seconds']:g} s",
                     f"{r['missing']} lost, y_d→x p99 {p99:.1f} ms", f"0 lost, p99 ≤ {r['target_p99_ms']:g} ms",
                     r["rc"] == 0 and r["missing"] == 0 and p99 <= r["target_p99_ms"]))
    if "identifier_step" in results:
        ms = results["identifier_step"]["Nk4000_Nt7_ms"]["median"]
        rows.append(("identifier step, N_k = 4000, N_t = 7", f"{ms:.2f} ms", f"≤ {IDENTIFIER_STEP_MS:g} ms",
                     ms <= IDENTIFIER_STEP_MS))
    if "diagnosis" in results:
        w = results["diagnosis"]["wall_s"]["median"]
        rows.append(("diagnosis of a 60 s, 1 kHz recording (figures)", f"{w:.1f} s", f"≤ {DIAGNOSIS_60S_S:g} s",
                     w <= DIAGNOSIS_60S_S))
        long_case = results["diagnosis"].get("long_case")
        if long_case:
            rows.append(("diagnosis of 10^5 samples (100 s at 1 kHz, figures)", f"{long_case['wall_s']:.1f} s",
                         f"≤ {DIAGNOSIS_1E5_S:g} s", long_case["wall_s"] <= DIAGNOSIS_1E5_S))
        joint = results["diagnosis"].get("joint")
        if joint:
            rows.append(("three 60 s, 1 kHz recordings diagnosed together (issue 28)", f"{joint['wall_s']:.1f} s",
                         f"≤ {joint['target_s']:g} s", joint["wall_s"] <= joint["target_s"]))
    so = results.get("scale_out")
    if so:
        w = so["wall_s"]
        same = so["identical_1_serial"] and so["identical_2_serial"]
        rows.append((f"blind study on Dask, {so['cases']} cases", f"serial {w['0']:.0f} s, 1 worker {w['1']:.0f} s, "
                     f"2 workers {w['2']:.0f} s ({so['speed_up_2_over_1']:.2f}x); results "
                     f"{'equal to' if same else 'DIFFERENT from'} the serial run's", "same results, a speed-up",
                     same and so["speed_up_2_over_1"] > 1.0))
    lines = ["## Issue 17's targets in this run", "", "| target | measured | bound | |", "|---|---|---|---|"]
    lines += [f"| {name} | {value} | {bound} | {_met(ok)} |" for name, value, bound, ok in rows]
    speed = []
    if c and "c_us" in c:
        # The bounds are absolute, and these machines' speed varies from run to run (2.6x between
        # two runs of 2026-12-17): the compiled C step is this run's measure of it.
        speed = ["", f"This machine's speed in this run: the compiled C step of Γ⁻¹ took {c['c_us']['median']:.3f} µs "
                     "per sample (section 1); compare runs by it."]
    return lines + speed + ["", "Where a target is not met, docs/benchmarks.md says why, with the profile.", ""]


def write_markdown(results, path):
    m = results["machine"]
    lines = ["# Benchmarks", "", f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, numpy {m['numpy']}, "
             f"OPENBLAS_NUM_THREADS={m['blas_threads']}. Date {m['date']}. Command: `{m['command']}` "
             "(results also in `bench/results.json`). Figures: min / median / max over repeats.", ""]
    for added in results.get("added", []):
        lines += [f"Items {', '.join(added['items'])} re-measured on {added['date']} with `{added['command']}`.", ""]
    lines += issue17_targets(results)
    c = results.get("compensator")
    if c:
        lines += ["## 1. Compensator Γ⁻¹ per sample (node code path, chunks of 10)", "",
                  "| | min | median | max |", "|---|---|---|---|",
                  f"| ours, mean [µs] | {c['ours_us']['min']:.2f} | {c['ours_us']['median']:.2f} | "
                  f"{c['ours_us']['max']:.2f} |",
                  f"| ours, p99 [µs] | {c['ours_p99_us']['min']:.2f} | {c['ours_p99_us']['median']:.2f} | "
                  f"{c['ours_p99_us']['max']:.2f} |",
                  f"| straightforward numpy per sample [µs] | {c['baseline_us']['min']:.2f} | "
                  f"{c['baseline_us']['median']:.2f} | {c['baseline_us']['max']:.2f} |",
                  f"| ratio ours / baseline | {c['ratio']['min']:.2f} | {c['ratio']['median']:.2f} | "
                  f"{c['ratio']['max']:.2f} |",
                  *([f"| handover record write per chunk of 10 [µs] | {c['handover_us_per_chunk']['min']:.2f} | "
                     f"{c['handover_us_per_chunk']['median']:.2f} | {c['handover_us_per_chunk']['max']:.2f} |",
                     f"| ratio handover write / the chunk's commands | {c['handover_vs_chunk']['min']:.2f} | "
                     f"{c['handover_vs_chunk']['median']:.2f} | {c['handover_vs_chunk']['max']:.2f} |"]
                    if "handover_us_per_chunk" in c else []),
                  *([f"| limit: the same recursion in C (gcc -O3 -march=native), whole signal [µs] | "
                     f"{c['c_us']['min']:.3f} | {c['c_us']['median']:.3f} | {c['c_us']['max']:.3f} |",
                     f"| ratio ours / C | {c['ours_vs_c']['min']:.1f} | {c['ours_vs_c']['median']:.1f} | "
                     f"{c['ours_vs_c']['max']:.1f} |"] if "c_us" in c else []),
                  "", f"Target: at most {c['target_us']:g} µs per sample"
                  + (f" and {c['target_vs_c']:g}x the C recursion (largest difference of its commands from ours: "
                     f"{c['c_max_difference']:.1e} V)" if "c_us" in c else "") + ".", ""]
    if "regressor" in results:
        lines += ["## 2. Regressor Φ and A_i for one database", "",
                  "| N_k | ours [ms] min / median / max | per-sample loop [ms] (median) | ratio (min / median / max) |",
                  "|---|---|---|---|"]
        for k, r in results["regressor"].items():
            o = r["ours_ms"]
            lines.append(f"| {k[2:]} | {o['min']:.2f} / {o['median']:.2f} / {o['max']:.2f} | "
                         f"{r['per_sample_loop_ms']['median']:.1f} | "
                         f"{r['ratio']['min']:.3f} / {r['ratio']['median']:.3f} / {r['ratio']['max']:.3f} |")
        lines += ["", "Target: at most 10 ms for N_k = 4000.", ""]
    for n_k, qp in results.get("qp", {}).items():
        lines += [f"## 3. QP solvers on the {qp['problems']} recorded QPs of a set B run ({n_k}, N_t = 7)", "",
                  "| solver | median [ms] | min | max | vs ProxQP cold | max constraint violation | failed |",
                  "|---|---|---|---|---|---|---|"]
        for name, r in qp["solvers"].items():
            viol = "—" if r["max_violation"] is None else f"{r['max_violation']:.1e}"
            lines.append(f"| {name} | {r['ms']['median']:.3f} | {r['ms']['min']:.3f} | {r['ms']['max']:.3f} | "
                         f"{r['median_vs_proxqp_cold']:.2f} | {viol} | {r['failed']} |")
        lines += [f"- {name}: {r['reason']}" for name, r in qp["solvers"].items() if r.get("reason")]
        lines.append("")
    if "identifier_step" in results:
        s = results["identifier_step"]["Nk4000_Nt7_ms"]
        lines += [f"Identifier's whole per-database step, N_k = 4000, N_t = 7: {s['min']:.2f} / {s['median']:.2f} / "
                  f"{s['max']:.2f} ms (target {results['identifier_step']['target_ms']:g} ms).", ""]
    if "ros" in results:
        r = results["ros"]
        lines += ["## 4. ROS loop (five processes, chunks of 10)", "",
                  "| run | samples missing | y_d→x p50 / p99 / max [ms] | "
                  "x→y p50 / p99 / max [ms] | CPU % stage / identifier / compensator / recorder / planner |",
                  "|---|---|---|---|---|"]
        for name, v in r.items():
            if not (name.startswith("real_time") or name.startswith("rate_")):
                continue
            cpu = " / ".join(f"{v['cpu'].get(n, float('nan')):.0f}" for n in
                             ("stage", "identifier", "compensator", "recorder", "planner"))
            lat = [" / ".join(f"{q:.2f}" for q in v[k]) for k in ("desired_to_command", "command_to_measured")]
            lines.append(f"| {name} ({v['seconds']:g} s) | {v['missing']} | {lat[0]} | {lat[1]} | {cpu} |")
        lines += ["", f"Highest rate factor tried without a lost sample: {r['highest_lossless_rate_factor']} "
                  f"(runs of {ROS_RATE_SECONDS:g} simulated seconds, tried in "
                  f"turn: {', '.join(f'{x:g}' for x in ROS_RATES)}).", ""]
        prof = r.get("node_profile")
        if prof is not None and not prof["nodes"]:
            lines += ["py-spy could not attach to the node processes (it needs ptrace permission).", ""]
        if prof and prof["nodes"]:
            kinds = ("idle (waiting for messages)", "rclpy executor and callbacks' glue", "Publisher.publish",
                     "project code")
            lines += [f"Where each node's time goes at rate factor {prof['rate_factor']:g} (py-spy, "
                      f"{prof['profile_s']:g} s per process, `bench/node_profile.py`):", "",
                      "| node | " + " | ".join(kinds) + " |", "|---|" + "---|" * len(kinds)]
            for name, v in prof["nodes"].items():
                shares = " | ".join(f"{100 * v['shares'].get(k, 0.0):.0f} %" for k in kinds)
                lines.append(f"| {name} | {shares} |")
            lines.append("")
    if "offline" in results:
        o = results["offline"]["simulated_per_wall"]
        lines += ["## 5. Offline paper experiment", "",
                  f"All {results['offline']['configurations']} configurations, {results['offline']['duration_s']:g} s "
                  f"each: {o['min']:.1f} / {o['median']:.1f} / {o['max']:.1f} simulated seconds per wall second "
                  "(target 50).", ""]
    if "diagnosis" in results:
        dg = results["diagnosis"]
        w = dg["wall_s"]
        lines += ["## 6. Diagnosis of a 60 s, 1 kHz recording", "",
                  f"`diagnose --real --sim` (2 processes, figures included) on {len(dg['cases'])} blind cases of "
                  f"{dg['duration_s']:g} s ({dg['samples']} samples): {w['min']:.1f} / {w['median']:.1f} / "
                  f"{w['max']:.1f} s wall (target {dg['target_s']:g} s).", ""]
        lines += [f"- hidden {c['hidden'] or 'none'}, named {c['named'] or 'none'}: {c['wall_s']:.1f} s"
                  for c in dg["cases"]]
        if "long_case" in dg:
            c = dg["long_case"]
            lines += ["", f"10^5 samples (a 100 s case, seed 901): {c['wall_s']:.1f} s wall "
                          f"(target {c['target_s']:g} s); hidden {c['hidden'] or 'none'}, "
                          f"named {c['named'] or 'none'}."]
        if "joint" in dg:
            c = dg["joint"]
            lines += ["", f"Three recordings of {c['duration_s']:g} s at 1 kHz (sines at 1, 5 and 20 Hz, a 3 ms delay "
                          f"hidden) diagnosed together, 2 processes: {c['wall_s']:.1f} s wall (target "
                          f"{c['target_s']:g} s); named {c['named'] or 'none'}."]
        lines.append("")
    if "memory" in results:
        mem = results["memory"]
        lines += ["## 7. Memory of each node over a 10-minute run", "",
                  f"{mem['simulated_s']:g} simulated seconds at rate factor {mem['rate_factor']:g} "
                  f"(`bench/memory.py`, exit code {mem['rc']}); VmRSS sampled every second.", "",
                  "| node | RSS after 1/10 of the run [MiB] | at the end | peak | growth over the last 9/10 | "
                  "over the second half |", "|---|---|---|---|---|---|"]
        lines += [f"| {n} | {v['rss_after_tenth_mib']:.1f} | {v['rss_end_mib']:.1f} | {v['peak_mib']:.1f} | "
                  f"{v['growth_mib']:+.1f} | {v.get('growth_second_half_mib', float('nan')):+.1f} |"
                  for n, v in mem["nodes"].items()]
        lines += ["", "The publishers' transient_local histories (1000 chunks, 100 databases) fill during the "
                  "first 100 s by design; growth over the second half is what would be a leak."]
        lines.append("")
    if "ten_khz" in results:
        sys.path.insert(0, str(HERE))
        import ten_khz  # noqa: E402  (bench helper)
        lines += ["## 8. The loop at 10 kHz and at 1 kHz in large chunks (`bench/ten_khz.py`)", "",
                  "One axis, set B, in real time; CPU in % of one core over 60 % of each run; y_d→x is desired → "
                  "command as the recorder received the chunks.", "", *ten_khz.table(results["ten_khz"]["rows"]), ""]
    if "scale_out" in results:
        so = results["scale_out"]
        w = so["wall_s"]
        lines += ["## 9. The blind study on Dask distributed (`bench/scale_out.py`)", "",
                  f"{so['cases']} own-family cases of {so['duration_s']:g} s: serially {w['0']:.1f} s, on a "
                  f"LocalCluster of 1 worker {w['1']:.1f} s, of 2 workers {w['2']:.1f} s: "
                  f"{so['speed_up_2_over_1']:.2f}x over one worker. results.json equal to the serial run's "
                  f"(timings apart): 1 worker {so['identical_1_serial']}, 2 workers {so['identical_2_serial']}.", ""]
    if "composed" in results:
        sys.path.insert(0, str(HERE))
        import composed  # noqa: E402  (bench helper)
        lines += ["## 10. The loop composed in one process (`bench/composed.py`)", "",
                  "One axis, set B, 1 kHz in real time; per chunk size the five processes (`run_loop`), then the "
                  "same nodes in one process on one executor (`run_loop --composed`), side by side in one run. CPU "
                  "in % of one core over 60 % of each run.", "", *composed.table(results["composed"]["rows"]), "",
                  *composed.profile_lines(results["composed"]["profile"]), ""]
    if "scan_loop" in results:
        sys.path.insert(0, str(HERE))
        import scan_loop  # noqa: E402  (bench helper)
        lines += ["## 11. A raster with the dynamics compensated (`bench/scan_loop.py`)", "",
                  f"A raster at {scan_loop.LINE_RATE:g} lines/s in real time on the simulated stage with the physics "
                  "of `make scans` switched on (a delay, an amplifier low-pass, a resonance); per stage the MPI "
                  "alone, then the MPI with the dynamics inverted with preview (`--dynamics`), side by side in one "
                  "run. CPU in % of one core over 60 % of each run.", "",
                  *scan_loop.table(results["scan_loop"]["rows"]), ""]
    if "profile" in results:
        lines += ["## Profile (pyinstrument, `bench/hotspots.py`)", "",
                  "Functions with the most self time in each hot path; call trees in out/profile/.", "",
                  "| workload | wall [s] | function | share of wall |", "|---|---|---|---|"]
        for name, prof in results["profile"].items():
            for i, f in enumerate(prof["top_self"][:3]):
                lines.append(f"| {name if i == 0 else ''} | {prof['duration_s']:.2f} | `{f['function']}` | "
                             f"{100 * f['share']:.0f} % |" if i == 0 else
                             f"| | | `{f['function']}` | {100 * f['share']:.0f} % |")
        lines.append("")
    path.write_text("\n".join(lines))


def _memory(quick):
    sys.path.insert(0, str(HERE))
    from memory import measure as measure_memory  # noqa: E402  (bench helper)
    return measure_memory(60.0 if quick else 600.0, 5.0)


def _qp(structure, quick):
    out = {}
    for n_k in (1000, 4000):
        problems = recorded_qps(structure, n_k, 12.0 if quick else 40.0)
        out[f"Nk{n_k}"] = {"problems": len(problems), "solvers": bench_qp(structure, problems)}
    return out


#: Every item in the order `make bench` runs them: (label, {result key: measure(structure, quick)}).
ITEMS = {
    "profile": ("profile", {"profile": lambda s, q: run_profiles(s)}),
    "compensator": ("1. compensator step", {"compensator": lambda s, q: bench_compensator(
        identified_weights(s), 2 if q else 7, 2000 if q else 10000)}),
    "regressor": ("2. regressor and the identifier step", {
        "regressor": lambda s, q: bench_regressor(s, 2 if q else 7),
        "identifier_step": lambda s, q: bench_identifier_step(s, 2 if q else 7)}),
    "qp": ("3. QP solvers", {"qp": _qp}),
    "offline": ("5. offline experiment", {"offline": lambda s, q: bench_offline(1 if q else 3, 10.0 if q else 60.0)}),
    "diagnosis": ("6. diagnosis", {"diagnosis": lambda s, q: bench_diagnosis(1 if q else 3)}),
    "ros": ("4. ROS loop", {"ros": lambda s, q: bench_ros(15.0 if q else 60.0, (5,) if q else ROS_RATES)}),
    "memory": ("7. memory over 10 simulated minutes", {"memory": lambda s, q: _memory(q)}),
    "ten_khz": ("8. the loop at 10 kHz, and at 1 kHz in large chunks", {"ten_khz": lambda s, q: _ten_khz(q)}),
    "scale_out": ("9. the blind study on Dask: serial, 1 and 2 workers", {"scale_out": lambda s, q: _scale_out(q)}),
    "composed": ("10. the loop composed in one process beside the separate processes",
                 {"composed": lambda s, q: _composed(q)}),
    "scan_loop": ("11. a raster with the dynamics compensated, at 1 and 10 kHz",
                  {"scan_loop": lambda s, q: _scan_loop(q)}),
}
ROS_ITEMS = ("ros", "memory", "ten_khz", "composed", "scan_loop")


def _composed(quick):
    sys.path.insert(0, str(HERE))
    import composed  # noqa: E402  (bench helper)
    return {"rows": composed.measure_all(15.0 if quick else 30.0), "profile": composed.profile()}


def _ten_khz(quick):
    sys.path.insert(0, str(HERE))
    import ten_khz  # noqa: E402  (bench helper)
    return {"rows": ten_khz.measure_all(15.0 if quick else 60.0)}


def _scan_loop(quick):
    sys.path.insert(0, str(HERE))
    import scan_loop  # noqa: E402  (bench helper)
    return {"rows": scan_loop.measure_all(10.0 if quick else 30.0)}


def _scale_out(quick):
    sys.path.insert(0, str(HERE))
    import scale_out  # noqa: E402  (bench helper)
    with tempfile.TemporaryDirectory(prefix="piezo-scale-out-") as tmp:
        return scale_out.measure(2 if quick else 4, 10.0 if quick else 30.0, pathlib.Path(tmp))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (for a smoke test)")
    ap.add_argument("--skip-ros", action="store_true")
    ap.add_argument("--only", nargs="+", choices=tuple(ITEMS),
                    help="run only these items and merge them into the existing bench/results.json")
    args = ap.parse_args()
    structure = default_structure()
    if args.only:
        # Merged into the last full run's results; without one (a fresh clone), these items alone.
        existing = HERE / "results.json"
        results = json.loads(existing.read_text()) if existing.is_file() else {"machine": machine()}
        names = [n for n in ITEMS if n in args.only]
    else:
        results = {"machine": machine()}
        names = [n for n in ITEMS if not (args.skip_ros and n in ROS_ITEMS)]
    for name in names:
        label, measures = ITEMS[name]
        print(label, flush=True)
        for key, measure in measures.items():
            results[key] = measure(structure, args.quick)
    if args.only:
        # One line per item, the newest measurement's.
        added = [a for a in results.get("added", []) if not set(a["items"]) <= set(args.only)]
        results["added"] = added + [{"items": args.only, "date": machine()["date"],
                                     "command": "python bench/run.py --only " + " ".join(args.only)}]
    (HERE / "results.json").write_text(json.dumps(results, indent=1))
    write_markdown(results, HERE.parent / "BENCHMARKS.md")
    print((HERE.parent / "BENCHMARKS.md").read_text())


if __name__ == "__main__":
    main()
