# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Starting compensated from a weights file instead of from no weights (issue 12).

    python bench/warm_start.py [--seeds 0,1,2,3] [--out DIR]     (inside ``source env.sh``)

For each seed s: a run on seed s + 100 (another trajectory and sensor noise) writes its last
identified weights with ``save_weights``; the run on seed s then starts from
``load_weights`` of that file, as the compensator's ``initial_weights`` parameter does.
Prints the whole-run NRMSE (Eq. 10, database 0 included) cold and warm, offline, 60 s of
set A and set B, for the paper's (N_k, N_t) = (1000, 7) and (4000, 7).
"""
from __future__ import annotations

import argparse
import pathlib
import tempfile

from piezo_experiments.experiment import Config, run_config, trajectory
from piezo_hysteresis.identification.qp import Status
from piezo_hysteresis.runtime.weights_file import load_weights, save_weights

CONFIGS = {"N_k 1000, N_t 7": Config(1000, 7), "N_k 4000, N_t 7": Config(4000, 7)}


def last_weights(record):
    solved = [r.weights for r in record.results if r.weights is not None and r.status == Status.SOLVED]
    if not solved:
        raise RuntimeError("the donor run identified no weights")
    return solved[-1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2,3")
    parser.add_argument("--out", type=pathlib.Path, default=None,
                        help="where the weights files go (default: a temp dir)")
    args = parser.parse_args(argv)
    folder = args.out or pathlib.Path(tempfile.mkdtemp(prefix="warm_start_"))
    folder.mkdir(parents=True, exist_ok=True)
    print("| set | configuration | seed | cold | warm |")
    print("|---|---|---|---|---|")
    for set_name in ("A", "B"):
        for label, config in CONFIGS.items():
            for seed in (int(s) for s in args.seeds.split(",")):
                donor = run_config(config, trajectory(set_name, seed + 100, 60.0), seed + 100)
                path = save_weights(folder / f"{set_name}_{config.database_size}_{seed}.yaml", last_weights(donor),
                                    {"source": f"set {set_name}, seed {seed + 100}"})
                y_d = trajectory(set_name, seed, 60.0)
                cold = run_config(config, y_d, seed).nrmse()
                warm = run_config(config, y_d, seed, initial_weights=load_weights(path)[0]).nrmse()
                print(f"| {set_name} | {label} | {seed} | {cold:.4f} | {warm:.4f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
