#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Choose the identifier options beyond the paper on development seeds (100-102) only.

The experiment table (`experiment paper`, seed 0) is never used to pick a value. Prints the
mean whole-run NRMSE and NRMSE from the second database over the seeds, per set and option.
Usage (inside `source env.sh`): python bench/explore_options.py [NAME-SUBSTRING ...]
"""
import numpy as np

from piezo_experiments.experiment import Config, run_config, trajectory

DEV_SEEDS = (100, 101, 102)
CANDIDATES = {
    "Nk1000_Nt1": Config(1000, 1), "Nk1000_Nt7": Config(1000, 7),
    **{f"forget{lam}_Nt200": Config(1000, 200, forgetting_factor=lam) for lam in (0.7, 0.85, 0.95)},
    "forget0.85_Nt50": Config(1000, 50, forgetting_factor=0.85),
    **{f"Nt1_prox{mu}": Config(1000, 1, weight_change_penalty=mu) for mu in (0.01, 0.1, 1.0)},
    **{f"Nt1_ridge{r}": Config(1000, 1, ridge=r) for r in (1e-4, 1e-3, 1e-2)},
    **{f"Nt1_skip{e}": Config(1000, 1, min_excitation=e) for e in (0.3, 0.5)},
    "Nt7_prox0.01": Config(1000, 7, weight_change_penalty=0.01),
}


def main():
    import sys
    only = sys.argv[1:]
    print("set  option               whole run   from 2nd database   (mean over seeds 100-102)")
    for set_name in ("A", "B"):
        for name, config in CANDIDATES.items():
            if only and not any(o in name for o in only):
                continue
            runs = [run_config(config, trajectory(set_name, seed, 60.0), seed) for seed in DEV_SEEDS]
            whole = np.mean([r.nrmse() for r in runs])
            later = np.mean([r.nrmse(2) for r in runs])
            print(f"{set_name:3s}  {name:20s} {whole:9.4f}   {later:9.4f}", flush=True)


if __name__ == "__main__":
    main()
