# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_bringup paper_via_ros CONFIG [--set B] --out DIR`: one configuration of the paper
experiment through the ROS nodes, against the same configuration offline.

Runs the loop's processes (run_loop) with the configuration's N_k, N_t and identifier
options, records a bag, and compares its tracking NRMSE with the offline run of
``experiment paper`` (piezo_experiments) on the same trajectory and seed; writes
DIR/via_ros.json.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from piezo_experiments.experiment import CONFIGS, SETS, run_config, trajectory
from piezo_hysteresis import nrmse
from piezo_recordings.bag import read_loop_bag

from .loop_processes import LoopConfig
from .run_loop import run


def via_ros(out: pathlib.Path, name: str, set_name: str, duration: float, seed: int, rate_factor: float) -> dict:
    """One configuration through the five ROS processes, against the same configuration offline."""
    config = CONFIGS[name]
    if config.database_size is None:
        raise ValueError(f"{name}: an uncompensated configuration has nothing to compare")
    cfg = LoopConfig(bag=str(out / "bag"), axes=("x",), trajectory_set=set_name.lower(), duration=duration,
                     database_size=config.database_size, window_size=config.window_size,
                     rate_factor=rate_factor, seed=seed,
                     identifier_options={"forgetting_factor": config.forgetting_factor,
                                         "weight_change_penalty": config.weight_change_penalty,
                                         "min_excitation": config.min_excitation,
                                         "validation_gate": config.validation_gate,
                                         "gate_margin": config.gate_margin, "gate_history": config.gate_history})
    rc = run(cfg, out / "logs")
    if rc != 0:
        raise RuntimeError(f"the ROS loop failed (exit {rc}); logs in {out / 'logs'}")
    bag = read_loop_bag(out / "bag", "x")
    y_d, y = bag.tracks["/x/desired"].values, bag.tracks["/x/measured"].values
    offline = run_config(config, trajectory(set_name, seed, duration), seed)
    if not np.array_equal(offline.y_desired, y_d):
        raise RuntimeError("the planner's trajectory differs from the offline trajectory")
    result = {"config": name, "set": set_name, "duration_s": duration, "seed": seed, "rate_factor": rate_factor,
              "nrmse_ros": nrmse(y_d, y), "nrmse_offline": offline.nrmse(),
              "missing_samples": {t: int(tr.missing.size) for t, tr in bag.tracks.items()}}
    result["relative_difference"] = abs(result["nrmse_ros"] - result["nrmse_offline"]) / result["nrmse_offline"]
    (out / "via_ros.json").write_text(json.dumps(result, indent=1))
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="paper_via_ros", description=__doc__.splitlines()[0])
    ap.add_argument("config", choices=[c for c in CONFIGS if CONFIGS[c].database_size],
                    help="the configuration of experiment paper to run through the ROS nodes")
    ap.add_argument("--set", default="B", type=str.upper, choices=list(SETS), help="trajectory set (default B)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds (default 60)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rate-factor", type=float, default=2.0, help="simulated seconds per wall second (default 2)")
    ap.add_argument("--out", type=pathlib.Path, required=True)
    args = ap.parse_args(argv)
    try:
        result = via_ros(args.out, args.config, args.set, args.duration, args.seed, args.rate_factor)
    except RuntimeError as exc:
        print(f"paper_via_ros: {exc}", file=sys.stderr)
        return 1
    print(f"{args.config}, set {args.set}: NRMSE over ROS {result['nrmse_ros']:.5f}, offline "
          f"{result['nrmse_offline']:.5f} (difference {100 * result['relative_difference']:.2f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
