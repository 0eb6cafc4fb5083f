# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_bringup demo` (what `make demo` runs): the tracking loop over ROS 2, recorded and plotted.

60 s of the paper's set B ({-3, -1, 0, 1, 3} sensor volts) on the simulated X axis (or
``--axes x,y,z``: the 3-D pick-and-place set, every axis at once) with N_k = 1000 and
N_t = 7: the stage, a recorder and per axis a planner, compensator and identifier, a
rosbag2 of every topic, then from the bag alone the tracking NRMSE per database and axis,
the same trajectory uncompensated, a plot like the paper's Fig. 6 per axis and, with
several axes, the path desired against measured.
`--offline` runs the same core objects without ROS, much faster than real time.
"""
from __future__ import annotations

import datetime
import pathlib
import signal
import sys

from tqdm import tqdm

from .run_loop import config_from, parser, run


def print_table(per_unc, per_comp) -> None:
    print(" database   uncompensated   compensated")
    for i, (u, c) in enumerate(zip(per_unc, per_comp)):
        print(f"{i:9d}   {u:13.4f}   {c:11.4f}")


def offline(args) -> int:
    from piezo_experiments.experiment import Config, run_config, trajectory
    args.trajectory_set = args.trajectory_set or "b"
    y_d = trajectory(args.trajectory_set.upper(), args.seed, args.duration)
    records = {}
    for label, config in (("uncompensated", Config(None)), ("compensated", Config(args.database_size, args.window))):
        with tqdm(total=y_d.size, desc=f"{label:>13}", unit="sample", unit_scale=True, leave=False,
                  disable=None) as bar:
            records[label] = run_config(config, y_d, args.seed, progress=bar.update)
    comp, unc = records["compensated"], records["uncompensated"]
    print(f"offline: set {args.trajectory_set.upper()}, axis x, {args.duration:g} s, "
          f"N_k = {args.database_size}, N_t = {args.window}")
    print_table(unc.nrmse_per_database(), comp.nrmse_per_database())
    print(f"NRMSE over the whole run:      uncompensated {unc.nrmse():.4f}   compensated {comp.nrmse():.4f}")
    print(f"NRMSE from database 3 on:      uncompensated {unc.nrmse(3):.4f}   compensated {comp.nrmse(3):.4f}"
          f"   (factor {unc.nrmse(3) / comp.nrmse(3):.1f})")
    return 0


def main(argv=None) -> int:
    from piezo_ros.stopping import StopRequest
    stop = StopRequest()              # a Ctrl-C stops the loop cleanly (run_loop.run)
    ap = parser(__doc__.splitlines()[0], out_help="output directory (default out/demo-<time>)")
    ap.add_argument("--offline", action="store_true", help="run the core offline, without ROS processes")
    args = ap.parse_args(argv)
    if args.offline:
        return offline(args)
    if args.out is None:
        args.out = pathlib.Path("out") / datetime.datetime.now().strftime("demo-%Y%m%d-%H%M%S")
    if (args.out / "bag").exists():
        print(f"demo: {args.out / 'bag'} exists already; choose another --out", file=sys.stderr)
        return 2
    cfg = config_from(args)
    print(f"running the loop over ROS 2: set {cfg.trajectory_set.upper()}, axes {','.join(cfg.axes)}, "
          f"{cfg.duration:g} s at rate factor {cfg.rate_factor:g}, N_k = {cfg.database_size}, N_t = {cfg.window_size}",
          flush=True)
    rc = run(cfg, args.out / "logs", stop=stop)
    if stop:
        print(f"demo: stopped by {signal.Signals(stop.signal).name}; every node stopped, bag in {cfg.bag}")
        return 0
    if rc != 0:
        return rc
    from .tracking_report import plot_path, plot_tracking, summarise_run
    reports = {}
    for summary in summarise_run(cfg.bag, cfg.axes, cfg.database_size, cfg.seed, cfg.stage):
        axis, report = summary.axis, summary.report
        reports[axis] = report
        print("\n" + summary.line())
        if report.unmeasured:
            print(f"note: {report.unmeasured} of {report.y.shape[0]} samples were not measured (lost or held); every "
                  "NRMSE below is over the measured samples only, '  nan' where a database has none")
        print_table(report.per_database(report.y_uncompensated), report.per_database(report.y))
        print(f"NRMSE over the whole run:      uncompensated {report.nrmse_uncompensated():.4f}   "
              f"compensated {report.nrmse():.4f}")
        print(f"NRMSE from database 3 on:      uncompensated {report.nrmse_uncompensated(3):.4f}   "
              f"compensated {report.nrmse(3):.4f}   (factor {report.nrmse_uncompensated(3) / report.nrmse(3):.1f})")
        name = "tracking.png" if len(cfg.axes) == 1 else f"tracking_{axis}.png"
        plot = plot_tracking(report, args.out / name,
                             f"Set {cfg.trajectory_set.upper()}, axis {axis}: N_k = {cfg.database_size}, "
                             f"N_t = {cfg.window_size} (over ROS 2, from the bag)")
        print(f"plot: {plot}")
    if len(cfg.axes) > 1:
        print(f"path: {plot_path(reports, args.out / 'path.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
