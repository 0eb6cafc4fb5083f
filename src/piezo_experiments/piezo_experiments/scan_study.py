# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Raster lines on a stage with drive-side and mechanical dynamics: uncompensated, the MPI
alone, the MPI with the dynamics inverted with preview (issue 30, item 3), offline.

The runs go through the compensator node's own stream logic
(:class:`~piezo_hysteresis.runtime.compensator_streams.CompensatorStreams` with its
:class:`~piezo_hysteresis.runtime.preview.PreviewChain`), the recursive identifier with its
gate, and the simulated stage with its optional physics switched on; the same run over ROS
gives the same numbers (docs/ros.md). ``python -m piezo_experiments.scan_study --out DIR``
(``make scans``) writes DIR/scans.json and DIR/scans.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys

import numpy as np

from piezo_experiments.closed_loop import run_streams_loop
from piezo_experiments.experiment import Config, loop_setup
from piezo_experiments.figures import scan_figure
from piezo_hysteresis.metrics import nrmse
from piezo_hysteresis.model.dynamics import Dynamics
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.runtime.compensator_streams import CompensatorStreams
from piezo_hysteresis.runtime.learning import LineLearning
from piezo_hysteresis.runtime.preview import PreviewChain
from piezo_hysteresis.runtime.scans import Raster
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant

#: Plausible physics per sample rate (the amplifier's bandwidth must lie below Nyquist).
PHYSICS = {
    "10 kHz": dict(sample_time=1e-4, database_size=4000, delay_s=0.0005, amplifier_cutoff_hz=1500.0,
                   resonance_hz=400.0, damping_ratio=0.1),
    "1 kHz": dict(sample_time=1e-3, database_size=1000, delay_s=0.002, amplifier_cutoff_hz=300.0,
                  resonance_hz=150.0, damping_ratio=0.1),
}
LINE_RATES = (10.0, 50.0, 100.0)
COMPENSATIONS = ("uncompensated", "MPI", "MPI + dynamics", "MPI + dynamics + learning")


def run(case: dict, line_rate: float, compensation: str, seconds: float = 12.0, seed: int = 1) -> dict:
    """NRMSE from database 3 of the fast axis of a raster (+-2.5 V sensor); with learning also
    the rms error per period (two lines) from the start of the learning on.
    """
    y_d, y, n_k, learning = track(case, line_rate, compensation, seconds, seed)
    out = {"nrmse": float(nrmse(y_d[3 * n_k:], y[3 * n_k:]))}
    if learning is not None:
        out["rms_per_period"] = [round(v, 7) for v in learning.rms_per_period]
        out["learning_stopped"] = learning.stopped
    return out


def track(case: dict, line_rate: float, compensation: str, seconds: float = 12.0, seed: int = 1):
    """(y_d, y, N_k, the learning or None) of one run."""
    ts, n_k = case["sample_time"], case["database_size"]
    physics = {k: case[k] for k in ("delay_s", "amplifier_cutoff_hz", "resonance_hz", "damping_ratio")}
    setup = loop_setup()
    # (compensator.yaml, as the node reads it; the simulated stage's time runs with its commands)
    params = {**setup.params, "database_size": n_k, "sample_time": ts, "measurement_timeout": 0.0}
    structure = dataclasses.replace(setup.structure, sample_time=ts)
    y_d = Raster(("x", "y"), (0.0, 0.0), (2.5, 2.5), ts, ramp_time=0.5, line_rate=line_rate).values(
        0, int(round(seconds / ts)))["x"]
    plant = AxisPlant(dataclasses.replace(DEFAULT_AXES["x"], sample_time_s=ts, seed=seed, **physics))
    chain = learning = None
    if compensation.startswith("MPI + dynamics"):
        chain = PreviewChain(Dynamics(ts, **physics), (params["x_min"], params["x_max"]), params["slew_rate"])
    if compensation.endswith("learning"):
        # The compensator node's defaults: gain 0.5, cutoff 0.4 of the sample rate, from database 3.
        learning = LineLearning(int(round(2 / line_rate / ts)), 0.5, 0.4 / ts, ts, start=3 * n_k)
    streams = CompensatorStreams.from_params(FeedforwardCompensator.from_params(structure, params), params,
                                             chain=chain, learning=learning)
    identifier = None if compensation == "uncompensated" else Config(n_k, 7, validation_gate=True).identifier(
        structure)
    record = run_streams_loop(y_d, plant, streams, identifier, 100)
    return y_d, record.y, n_k, learning


def figure(path: pathlib.Path, case_name: str = "1 kHz", line_rate: float = 50.0) -> pathlib.Path:
    """The last two periods of a raster and the error's spectrum from database 3: the MPI alone,
    with the dynamics, and with the learning on top.
    """
    case = PHYSICS[case_name]
    runs = {}
    for compensation in COMPENSATIONS[1:]:
        y_d, y, n_k, _ = track(case, line_rate, compensation)
        runs[compensation] = y
    title = f"raster, {line_rate:g} lines/s, {case_name} stage with delay, amplifier low-pass and resonance"
    return scan_figure(runs, y_d, case["sample_time"], int(round(2 / line_rate / case["sample_time"])), title,
                       path, start=3 * n_k)


def study(progress=print) -> dict:
    results = {}
    for name, case in PHYSICS.items():
        for rate in LINE_RATES:
            row = {c: run(case, rate, c) for c in COMPENSATIONS}
            results[f"{name}, {rate:g} lines/s"] = row
            progress(f"{name}, {rate:5g} lines/s: " + ", ".join(f"{c} {v['nrmse']:.5f}" for c, v in row.items()))
    return results


def learnt(rms: list, noise: float) -> str:
    """The learning's error after 1, 10 and 50 lines and where it ends (the median of the last
    ten periods), against the sensor noise.
    """
    r = np.asarray(rms)
    at = [f"{1e3 * r[min(lines // 2, r.size - 1)]:.2f}" for lines in (2, 10, 50)]
    return f"{' / '.join(at)} -> {1e3 * float(np.median(r[-10:])):.2f} mV (noise {1e3 * noise:.2f})"


def markdown(results: dict) -> str:
    noise = DEFAULT_AXES["x"].sensor_noise
    lines = ["| stage, raster | " + " | ".join(COMPENSATIONS) + " | MPI / MPI + dynamics | learning: rms error "
             "after 2 / 10 / 50 lines -> end |", "|---|" + "---|" * (len(COMPENSATIONS) + 2)]
    for key, row in results.items():
        lines.append(f"| {key} | " + " | ".join(f"{row[c]['nrmse']:.5f}" for c in COMPENSATIONS)
                     + f" | {row['MPI']['nrmse'] / row['MPI + dynamics']['nrmse']:.1f} x | "
                     + learnt(row["MPI + dynamics + learning"]["rms_per_period"], noise) + " |")
    physics = "; ".join(f"{n}: delay {1e3 * c['delay_s']:g} ms, amplifier {c['amplifier_cutoff_hz']:g} Hz, "
                        f"resonance {c['resonance_hz']:g} Hz (damping {c['damping_ratio']:g})"
                        for n, c in PHYSICS.items())
    return ("# Raster scans with dynamics (NRMSE from database 3, fast axis)\n\n" + physics + ".\n\n"
            + "\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, required=True)
    args = ap.parse_args(argv)
    results = study()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scans.json").write_text(json.dumps({"physics": PHYSICS, "nrmse": results}, indent=2) + "\n")
    (args.out / "scans.md").write_text(markdown(results) + "\n![a raster line](scan_line.png)\n")
    figure(args.out / "scan_line.png")
    print(f"written {args.out / 'scans.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
