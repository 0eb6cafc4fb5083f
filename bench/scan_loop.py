# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The scan loop over ROS with the dynamics compensated (issue 30, item 6): CPU and loss.

    python bench/scan_loop.py [--seconds 30]   (inside ``source env.sh``; item 11 of bench/run.py)

A raster at 50 lines/s on the simulated stage with the physics of ``make scans`` switched on
(``scan_study.PHYSICS``: a delay, an amplifier low-pass and a resonance), in real time, at
1 kHz (chunks of 10, the default) and at 10 kHz (chunks of 100). Each stage is run twice side
by side: the MPI alone (the baseline) and the MPI with the dynamics inverted with preview
(``--dynamics``, the same dynamics.yaml as the stage's hidden physics). Per run: samples
missing in the bag (lossless or not), y_d -> x latency, CPU per process over 60 % of the run,
the compensator's CPU against the baseline's, and the NRMSE from database 3 on.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import tempfile
import time

import numpy as np
import yaml

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from chunk_size import measure  # noqa: E402  (bench helper)
from loop_probe import NODES  # noqa: E402
from ten_khz import tracking  # noqa: E402

from piezo_experiments.scan_study import PHYSICS  # noqa: E402
from piezo_hysteresis.runtime.preview import write_dynamics  # noqa: E402
from piezo_hysteresis import physics  # noqa: E402

#: (stage of make scans, chunk): 1 kHz in the default chunks of 10, 10 kHz in chunks of 100.
STAGES = (("1 kHz", 10), ("10 kHz", 100))
LINE_RATE = 50.0
PHYSICS_KEYS = ("delay_s", "amplifier_cutoff_hz", "resonance_hz", "damping_ratio")


def write_files(case: dict, folder: pathlib.Path) -> tuple[pathlib.Path, pathlib.Path]:
    """The stage's hidden physics (a parameter file for the stage node) and the same physics as
    the dynamics.yaml the compensator inverts (the diagnosis' writer, its effect names by the
    effects' own stage fields).
    """
    stage = folder / "stage_physics.yaml"
    stage.write_text(yaml.safe_dump({"stage": {"ros__parameters": {"x": {k: case[k] for k in PHYSICS_KEYS}}}}))
    effects = {}
    for effect in physics.registered():
        for key, field in effect.stage_fields.items():
            if field in PHYSICS_KEYS:
                effects.setdefault(effect.name, {})[key] = case[field]
    dynamics = folder / "dynamics.yaml"
    write_dynamics(dynamics, effects, "x", "bench/scan_loop.py")
    return stage, dynamics


def measure_all(seconds: float = 30.0) -> list[dict]:
    """Per stage: the MPI alone, then the MPI with the dynamics, one run each."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="piezo-scan-bench-") as tmp:
        for name, chunk in STAGES:
            case = PHYSICS[name]
            stage, dynamics = write_files(case, pathlib.Path(tmp))
            for compensation, extra in (("MPI", {}), ("MPI + dynamics", {"dynamics_file": str(dynamics)})):
                r = measure(seconds, chunk, 1.0, case["sample_time"], case["database_size"],
                            tracking(case["database_size"]), trajectory_set="raster", line_rate=LINE_RATE,
                            stage_params=str(stage), **extra)
                r.update(stage=name, compensation=compensation, cpu_summed=float(np.nansum(list(r["cpu"].values()))))
                rows.append(r)
                print(f"{name}, {compensation}: rc {r['rc']}, missing {r['missing']}, "
                      f"compensator {r['cpu'].get('compensator', float('nan')):.1f} %, "
                      f"NRMSE {r['nrmse_from_db3']:.4f}", flush=True)
    return rows


def table(rows: list[dict]) -> list[str]:
    lines = ["| stage | chunk | compensation | rc | missing | y_d->x p50 / p99 [ms] | CPU summed | "
             + " | ".join(NODES) + " | compensator / its baseline | NRMSE from db 3 |",
             "|---|---|---|---|---|---|---|" + "---|" * len(NODES) + "---|---|"]
    baseline = {}
    for r in rows:
        cpu = r["cpu"]
        if r["compensation"] == "MPI":
            baseline[r["stage"]] = cpu.get("compensator", float("nan"))
        ratio = cpu.get("compensator", float("nan")) / baseline.get(r["stage"], float("nan"))
        p50, p99, _ = r["desired_to_command"]
        lines.append(f"| {r['stage']} | {r['chunk']} | {r['compensation']} | {r['rc']} | {r['missing']} | "
                     f"{p50:.1f} / {p99:.1f} | {r['cpu_summed']:.1f} | "
                     + " | ".join(f"{cpu.get(n, float('nan')):.1f}" for n in NODES)
                     + f" | {ratio:.2f} x | {r['nrmse_from_db3']:.4f} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args()
    rows = measure_all(args.seconds)
    print(f"raster {LINE_RATE:g} lines/s, {args.seconds:g} s in real time, one axis; CPU in % of one core "
          "over 60 % of the run")
    print("\n".join(table(rows)))
    (HERE / "scan_loop.json").write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1)
                                         + "\n")
    return 0 if all(r["rc"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
