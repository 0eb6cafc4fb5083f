# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_diagnosis diagnose`: locate a sim/real mismatch, name the missing physics, fit it.

    diagnose --real REAL [--sim SIM] [--axis x] --out DIR
    diagnose --real A B ... [--sim A_SIM B_SIM ...] --out DIR      (several recordings of one stage)
    diagnose --batch FOLDER [--axis x] --out DIR [--jobs 2 | --scheduler tcp://host:8786]

REAL and SIM are CSV files (t,x,y) or rosbag2 recordings of the project (the axis'
command and measured topics). Writes DIR/report.json, DIR/report.md with figures,
DIR/sim_params.yaml and DIR/weights.yaml. Exit code 2 with one line for unusable input.
``--batch`` diagnoses every recording in FOLDER on Dask workers (``batch.py``: which files
count, how a simulation is paired) and writes a table across them, DIR/summary.md; exit
code 2 if one of them was unusable. Several ``--real`` recordings are diagnosed together
(``joint.py``: one stage, the effects' parameters shared; report.json and report.md).
Without ROS: ``python -m piezo_diagnosis --real ...``.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

from piezo_hysteresis import ModelError
from piezo_recordings.recording import RecordingError

from . import scale_out
from .api import diagnose, diagnose_jointly
from .batch import run_batch


def _progress(quiet: bool):
    t0 = time.perf_counter()

    def say(msg):
        if not quiet:
            print(f"[{time.perf_counter() - t0:5.1f} s] {msg}", file=sys.stderr, flush=True)
    return say


def _batch(args) -> int:
    try:
        rows = run_batch(args.batch, args.out, args.axis, not args.no_figures, args.jobs, args.scheduler,
                         progress=not args.quiet)
    except RecordingError as exc:
        print(f"diagnose: {exc}", file=sys.stderr)
        return 2
    failed = [r for r in rows if "error" in r]
    for r in failed:
        print(f"diagnose: {r['recording']}: {r['error']}", file=sys.stderr)
    print(f"{len(rows) - len(failed)} of {len(rows)} recordings diagnosed; table in {args.out}/summary.md")
    return 2 if failed else 0


def _joint(args, say) -> int:
    try:
        report = diagnose_jointly(args.real, args.sim, axis=args.axis, out=args.out, jobs=max(1, args.jobs),
                                  progress=say)
    except (RecordingError, ModelError, ValueError) as exc:
        print(f"diagnose: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"diagnose: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    names = ", ".join(f"{e['name']} {e['params']}" for e in report.to_dict()["effects"]) or "none"
    print(f"{report.verdict}; accepted effects: {names}; report in {args.out}/report.md")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="diagnose", description=__doc__.splitlines()[0].split(": ", 1)[1])
    source = ap.add_mutually_exclusive_group(required=True)
    source.add_argument("--real", type=pathlib.Path, nargs="+", help="the real recording (CSV t,x,y or rosbag2); "
                        "several: recordings of one stage diagnosed together, the effects' parameters shared")
    source.add_argument("--batch", type=pathlib.Path, metavar="FOLDER",
                        help="diagnose every recording in FOLDER (and its sub-folders), one report each and a "
                             "summary table; --jobs/--scheduler then spread the recordings over Dask workers")
    ap.add_argument("--sim", type=pathlib.Path, nargs="+", help="the simulation of the same drive (CSV or rosbag2): "
                    "the nominal model; without it a free-weight MPI identified on REAL stands in; with several "
                    "recordings one per recording, paired by order")
    ap.add_argument("--axis", default="x", help="stage axis (picks the bag topics and the nominal model; default x)")
    ap.add_argument("--out", type=pathlib.Path, required=True, help="output directory")
    ap.add_argument("--no-figures", action="store_true", help="only report.json and sim_params.yaml")
    ap.add_argument("--quiet", action="store_true")
    scale_out.add_arguments(ap, jobs_help="; for one recording (--real), processes for its candidate fits")
    args = ap.parse_args(argv)
    scale_out.check_arguments(ap, args)
    if args.batch is not None:
        if args.sim is not None:
            ap.error("--sim with --batch: put each simulation beside its recording (sim.csv beside real.csv, "
                     "NAME.sim.csv beside NAME.csv)")
        return _batch(args)
    say = _progress(args.quiet)
    if args.sim is not None and len(args.sim) != len(args.real):
        ap.error(f"{len(args.real)} recordings (--real) but {len(args.sim)} simulations (--sim): they pair by order")
    if len(args.real) > 1:
        return _joint(args, say)
    try:
        report = diagnose(args.real[0], args.sim[0] if args.sim else None, axis=args.axis, out=args.out,
                          figures=not args.no_figures, jobs=max(1, args.jobs), progress=say)
    except (RecordingError, ModelError) as exc:
        print(f"diagnose: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"diagnose: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    summary = report.to_dict()
    say(f"done: {summary['verdict']}")
    names = ", ".join(f"{e['name']} {e['params']}" for e in summary["effects"]) or "none"
    print(f"{summary['verdict']}; accepted effects: {names}; held-out NRMSE (about the mean) nominal "
          f"{summary['nominal']['nrmse_holdout']:.5f} -> final {summary['final']['nrmse_holdout']:.5f}, plain play "
          f"{summary['baseline']['plain_play_nrmse_holdout']:.5f}; report in {args.out}/report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
