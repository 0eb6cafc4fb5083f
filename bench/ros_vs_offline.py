#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop over ROS 2 against the same configuration offline, for several seeds.

For each seed: 24 s of set B (N_k = 1000, N_t = 7, validation gate) through the five
processes at rate factor 2, and offline through the same core objects; prints both tracking NRMSE from the
third database on, the uncompensated NRMSE, the factor, and the largest difference of any
measured sample. Usage (inside `source env.sh`): python bench/ros_vs_offline.py [SEEDS...]
"""
import pathlib
import sys
import tempfile

import numpy as np

from piezo_recordings.bag import read_loop_bag
from piezo_experiments.experiment import CONFIGS, run_config, trajectory
from piezo_bringup.loop_processes import LoopConfig
from piezo_bringup.run_loop import run
from piezo_bringup.tracking_report import report_from_bag


def main():
    seeds = [int(s) for s in sys.argv[1:]] or [0, 1, 2, 3]
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    print("seed  ROS NRMSE  offline NRMSE  uncompensated  factor  max|y_ros - y_offline| [V]")
    for seed in seeds:
        out = pathlib.Path(tempfile.mkdtemp(prefix=f"ros-vs-offline-{seed}-"))
        cfg = LoopConfig(bag=str(out / "bag"), duration=24.0, rate_factor=2.0, seed=seed)
        if run(cfg, out / "logs", quiet=True) != 0:
            print(f"{seed:4d}  loop failed, logs in {out / 'logs'}")
            continue
        report = report_from_bag(read_loop_bag(out / "bag"), "x", 1000, seed)
        y_d = trajectory("B", seed, 24.0)
        assert np.array_equal(y_d, report.y_desired)
        # run_loop runs the shipped identifier.yaml: N_t = 7 with the validation gate.
        offline = run_config(CONFIGS["Nk1000_Nt7_gate"], y_d, seed)
        print(f"{seed:4d}  {report.nrmse(3):9.5f}  {offline.nrmse(3):13.5f}  {report.nrmse_uncompensated(3):13.5f}"
              f"  {report.nrmse_uncompensated(3) / report.nrmse(3):6.1f}  {np.max(np.abs(report.y - offline.y)):.2g}")


if __name__ == "__main__":
    main()
