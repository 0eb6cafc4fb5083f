# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The blind study on Dask distributed: serial vs 1 vs 2 local workers (issue 17, item 6).

    python bench/scale_out.py [--cases 6] [--duration 30] [--out DIR]     (inside ``source env.sh``)

Runs the same own-family blind cases (seed 0) three times, side by side: in this process
(``--jobs 0``), on a LocalCluster of one worker and of two; checks that the three
results.json are equal once the timings are left out, and prints the wall times and the
speed-up of two workers over one. Writes ``bench/scale_out.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import sys
import tempfile
import time

from piezo_diagnosis.studies.blind import run_study
from piezo_diagnosis.scale_out import without_timings

HERE = pathlib.Path(__file__).resolve().parent


def measure(cases: int, duration: float, out: pathlib.Path) -> dict:
    runs, results = {}, {}
    for jobs in (0, 1, 2):
        directory = out / f"jobs_{jobs}"
        t0 = time.perf_counter()
        run_study(directory, range(cases), seed=0, duration=duration, jobs=jobs, progress=False)
        runs[jobs] = time.perf_counter() - t0
        results[jobs] = without_timings(json.loads((directory / "results.json").read_text()))
        print(f"  jobs {jobs}: {runs[jobs]:.1f} s", flush=True)
    return {"cases": cases, "duration_s": duration, "wall_s": {str(k): v for k, v in runs.items()},
            "speed_up_2_over_1": runs[1] / runs[2], "speed_up_2_over_serial": runs[0] / runs[2],
            "identical_1_serial": results[1] == results[0], "identical_2_serial": results[2] == results[0],
            "cpus": os.cpu_count(), "machine": platform.machine()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=6)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", type=pathlib.Path)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="piezo-scale-out-") as tmp:
        r = measure(args.cases, args.duration, args.out or pathlib.Path(tmp))
    r["date"] = time.strftime("%Y-%m-%d")
    (HERE / "scale_out.json").write_text(json.dumps(r, indent=1) + "\n")
    w = r["wall_s"]
    print(f"blind study, {r['cases']} cases of {r['duration_s']:g} s: serial {w['0']:.1f} s, 1 worker {w['1']:.1f} s, "
          f"2 workers {w['2']:.1f} s; speed-up 2 vs 1 worker {r['speed_up_2_over_1']:.2f}x; results equal to the "
          f"serial run (timings apart): 1 worker {r['identical_1_serial']}, 2 workers {r['identical_2_serial']}")
    return 0 if r["identical_1_serial"] and r["identical_2_serial"] else 1


if __name__ == "__main__":
    sys.exit(main())
