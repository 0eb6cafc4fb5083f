# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The validation gate against the paper's identification: per-database tracking after convergence.

    python bench/gate_study.py [--seeds 0,1,2,3] [--out bench/gate_study.json]

Offline (the same core objects as the nodes), 60 s of set A and set B, N_k = 1000, for each
seed: the largest per-database RMSE after database 3 (absolute, V), the number of those
databases above 3x the run's median -- split into first visits (the trajectory goes beyond
the range of every earlier database, where no weights can know the stage yet) and
regressions (a range seen before, tracked worse) -- the whole-run NRMSE (Eq. 10) and how
many candidates the gate held back. The gate's margin and history were chosen on the
development seeds 100-102 (python bench/gate_study.py --seeds 100,101,102), not on these.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from piezo_experiments.experiment import Config, run_config, trajectory
from piezo_hysteresis.identification.qp import Status

VARIANTS = {
    "paper N_t = 7": Config(1000, 7),
    "N_t = 7 + gate": Config(1000, 7, validation_gate=True),
    "paper N_t = 1": Config(1000, 1),
    "N_t = 1 + gate": Config(1000, 1, validation_gate=True),
    "forgetting 0.85": Config(1000, 50, forgetting_factor=0.85),
    "forgetting 0.85 + gate (shipped)": Config(1000, 50, forgetting_factor=0.85, validation_gate=True),
}


def per_database(y_d: np.ndarray, y: np.ndarray, n_k: int) -> tuple[np.ndarray, np.ndarray]:
    """RMSE per database [V], and whether each database goes beyond all earlier ones' y_d range."""
    n = y_d.shape[0] // n_k
    rmse = np.array([np.sqrt(np.mean((y[i * n_k:(i + 1) * n_k] - y_d[i * n_k:(i + 1) * n_k]) ** 2)) for i in range(n)])
    first = np.zeros(n, dtype=bool)
    lo, hi = np.inf, -np.inf
    span = float(np.ptp(y_d)) or 1.0
    for i in range(n):
        part = y_d[i * n_k:(i + 1) * n_k]
        first[i] = part.min() < lo - 0.02 * span or part.max() > hi + 0.02 * span
        lo, hi = min(lo, part.min()), max(hi, part.max())
    return rmse, first


def study(seeds) -> dict:
    rows = []
    for set_name in "AB":
        for seed in seeds:
            y_d = trajectory(set_name, seed, 60.0)
            for name, config in VARIANTS.items():
                rec = run_config(config, y_d, seed)
                rmse, first = per_database(y_d, rec.y, 1000)
                late, late_first = rmse[3:], first[3:]
                bad = late > 3 * np.median(late)
                rows.append({"set": set_name, "seed": seed, "variant": name, "max_rmse_v": float(late.max()),
                             "above_3x_median": int(bad.sum()), "first_visits": int((bad & late_first).sum()),
                             "regressions": int((bad & ~late_first).sum()), "nrmse": rec.nrmse(),
                             "gated": sum(r.status == Status.GATED for r in rec.results)})
                print(f"set {set_name} seed {seed} {name:34s} max {rows[-1]['max_rmse_v']:.4f} V, above 3x median "
                      f"{rows[-1]['above_3x_median']} ({rows[-1]['first_visits']} first visits), NRMSE "
                      f"{rows[-1]['nrmse']:.4f}, gated {rows[-1]['gated']}", flush=True)
    return {"seeds": list(seeds), "rows": rows}


def markdown(result: dict) -> str:
    lines = ["| variant | set | largest per-database RMSE after db 3 [V] (seeds) | databases > 3x median: "
             "first visits + regressions | whole-run NRMSE | held back |", "|---|---|---|---|---|---|"]
    for name in VARIANTS:
        for set_name in "AB":
            rows = [r for r in result["rows"] if r["variant"] == name and r["set"] == set_name]
            maxima = ", ".join(f"{r['max_rmse_v']:.4f}" for r in rows)
            nrmses = ", ".join(f"{r['nrmse']:.4f}" for r in rows)
            lines.append(f"| {name} | {set_name} | {maxima} | {sum(r['first_visits'] for r in rows)} + "
                         f"{sum(r['regressions'] for r in rows)} | {nrmses} | {sum(r['gated'] for r in rows)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("bench/gate_study.json"))
    args = ap.parse_args(argv)
    result = study([int(s) for s in args.seeds.split(",")])
    args.out.write_text(json.dumps(result, indent=1))
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
