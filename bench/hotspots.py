#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Where the time goes: pyinstrument profiles of the hot code paths (issue 6, "profile first").

Profiles, with the paper-sized model:
  identifier   RecursiveIdentifier.add_database, N_k = 4000, N_t = 7 (20 databases)
  compensator  FeedforwardCompensator.command in the node's chunks of 10 (10 000 samples)
  offline      one configuration of the paper runner (set B, N_k 1000, N_t 7, 20 s)

For each it writes the call tree to out/profile/<name>.txt and returns the functions with the
most self time and their share, which `bench/run.py` puts in BENCHMARKS.md.
Usage (inside `source env.sh`): python bench/hotspots.py [--out DIR]
"""
from __future__ import annotations

import argparse
import collections
import json
import pathlib

from pyinstrument import Profiler
from workloads import identified_weights, identifier_databases

from piezo_experiments.closed_loop import run_closed_loop
from piezo_experiments.experiment import default_structure, trajectory
from piezo_hysteresis import RecursiveIdentifier
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.sim.stage import Stage

ROOT = pathlib.Path(__file__).resolve().parent.parent
INTERVAL_S = 2e-4


def _identifier(structure):
    databases = identifier_databases(27)
    identifier = RecursiveIdentifier(structure, 7)
    for i, (x, y) in enumerate(databases[:7]):      # fill the window first
        identifier.add_database(x, y, i * 4000)

    def work():
        for i, (x, y) in enumerate(databases[7:], start=7):
            identifier.add_database(x, y, i * 4000)
    return work


def _compensator(structure):
    y_d = trajectory("B", 1, 10.0)
    compensator = FeedforwardCompensator(structure, 4 / 3, (-7.5, 7.5), 1000)
    compensator.offer_weights(identified_weights(structure))

    def work():
        for k in range(0, y_d.shape[0], 10):
            compensator.command(y_d[k:k + 10])
    return work


def _offline(structure):
    y_d = trajectory("B", 0, 20.0)

    def work():
        run_closed_loop(y_d, Stage(seed=0)["x"], FeedforwardCompensator(structure, 4 / 3, (-7.5, 7.5), 1000, 1e-3),
                        RecursiveIdentifier(structure, 7))
    return work


WORKLOADS = {"identifier": _identifier, "compensator": _compensator, "offline": _offline}


def _self_times(frame, totals):
    if frame is None:
        return
    if not frame.is_synthetic:
        key = f"{frame.function} ({frame.file_path_short}:{frame.line_no})"
        totals[key] += frame.total_self_time
    for child in frame.children:
        _self_times(child, totals)


def profile(name, structure, out_dir: pathlib.Path, top=5):
    """Profile one workload; write its call tree and return the top functions by self time."""
    work = WORKLOADS[name](structure)
    profiler = Profiler(interval=INTERVAL_S)
    profiler.start()
    work()
    profiler.stop()
    session = profiler.last_session
    (out_dir / f"{name}.txt").write_text(profiler.output_text(unicode=False, color=False))
    totals: collections.Counter = collections.Counter()
    _self_times(session.root_frame(), totals)
    duration = session.duration
    tree = (out_dir / f"{name}.txt").resolve()
    return {"duration_s": duration, "tree": str(tree.relative_to(ROOT) if tree.is_relative_to(ROOT) else tree),
            "top_self": [{"function": k, "seconds": v, "share": v / duration} for k, v in totals.most_common(top)]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "profile"))
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    structure = default_structure()
    results = {name: profile(name, structure, out) for name in WORKLOADS}
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
