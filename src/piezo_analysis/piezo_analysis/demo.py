"""`ros2 run piezo_analysis demo`: the core on a simulated pick-and-place run, offline.

60 s of the paper's set B ({-3, -1, 0, 1, 3} sensor volts) on the simulated X axis,
N_k = 1000, N_t = 7, against the same trajectory uncompensated. Prints the tracking NRMSE
per database and overall.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from tqdm import tqdm

from piezo_hysteresis import RecursiveIdentifier, paper_structure
from piezo_hysteresis.compensator import FeedforwardCompensator
from piezo_hysteresis.stage import Stage
from piezo_hysteresis.trajectory import PickAndPlace

from .closed_loop import run_closed_loop

SET_B = (-3.0, -1.0, 0.0, 1.0, 3.0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds (default 60)")
    parser.add_argument("--database-size", type=int, default=1000, help="N_k (default 1000)")
    parser.add_argument("--window", type=int, default=7, help="N_t (default 7)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.database_size < 50 or args.window < 1:
        parser.error("need duration > 0, database size >= 50, window >= 1")

    sample_time = 1e-3
    y_d = PickAndPlace(SET_B, seed=args.seed, sample_time=sample_time).generate(int(round(args.duration / sample_time)))
    structure = paper_structure(max_abs_input=3.0, y_min=-3.3, y_max=3.3, sample_time=sample_time)
    records = {}
    for label, identify in (("uncompensated", False), ("compensated", True)):
        plant = Stage(seed=args.seed)["x"]
        compensator = FeedforwardCompensator(structure, plant.nominal_gain, (plant.params.input_min_v,
                                             plant.params.input_max_v), args.database_size)
        identifier = RecursiveIdentifier(structure, args.window) if identify else None
        with tqdm(total=y_d.size, desc=f"{label:>13}", unit="sample", unit_scale=True, leave=False,
                  disable=None) as bar:
            records[label] = run_closed_loop(y_d, plant, compensator, identifier, progress=bar.update)

    comp, unc = records["compensated"], records["uncompensated"]
    print(f"Set B, X axis, {args.duration:g} s, N_k = {args.database_size}, N_t = {args.window}")
    print(" database   uncompensated   compensated")
    for i, (u, c) in enumerate(zip(unc.nrmse_per_database(), comp.nrmse_per_database())):
        print(f"{i:9d}   {u:13.4f}   {c:11.4f}")
    print(f"NRMSE over the whole run:      uncompensated {unc.nrmse():.4f}   compensated {comp.nrmse():.4f}")
    print(f"NRMSE from database 3 on:      uncompensated {unc.nrmse(3):.4f}   compensated {comp.nrmse(3):.4f}"
          f"   (factor {unc.nrmse(3) / comp.nrmse(3):.1f})")
    failed = [r for r in comp.results if not r.ok]
    if failed:
        print(f"{len(failed)} of {len(comp.results)} identifications gave no weights: "
              + "; ".join(sorted({f'{r.status}: {r.message}' for r in failed})))
    return 0


if __name__ == "__main__":
    sys.exit(main())
