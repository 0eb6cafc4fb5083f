# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop at 10 kHz in real time (issue 17, item 3): T_s = 0.1 ms, 60 s, one axis.

    python bench/ten_khz.py [--seconds 60] [--chunks 100,200] [--database-size 4000]   (inside ``source env.sh``)

For each chunk size (samples per message) one run of the five processes with every node's
sample time at 0.1 ms (``run_loop --sample-time 0.0001``): samples missing in the bag,
y_d -> x latency (desired -> command as the recorder received them) p50 / p99 / max
against the target of two chunk periods, CPU per process over 60 % of the run, databases
and weight messages, and the tracking NRMSE from database 3 on. A 1 kHz run with chunks of
10 beside it is the baseline. Writes ``bench/ten_khz.json``.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from chunk_size import measure  # noqa: E402  (bench helper)
from loop_probe import NODES  # noqa: E402

from piezo_analysis.tracking_report import nrmse_measured  # noqa: E402


def tracking(database_size):
    def figures(bag):
        y_d, y = bag.tracks["/x/desired"].values, bag.tracks["/x/measured"].values
        n = min(y_d.shape[0], y.shape[0])
        k0 = 3 * database_size
        return {"nrmse_from_db3": nrmse_measured(y_d[k0:n], y[k0:n]) if n > k0 else float("nan")}
    return figures


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--chunks", default="100,200")
    ap.add_argument("--database-size", type=int, default=4000, help="N_k at 10 kHz (default 4000: 0.4 s)")
    args = ap.parse_args()
    rows = [measure(args.seconds, 10, 1.0, 1e-3, 1000, tracking(1000))]
    for chunk in (int(c) for c in args.chunks.split(",")):
        rows.append(measure(args.seconds, chunk, 1.0, 1e-4, args.database_size, tracking(args.database_size)))
    print(f"{args.seconds:g} s in real time, one axis; CPU in % of one core over 60 % of the run")
    print("| T_s | chunk | target p99 | rc | missing | y_d->x p50 / p99 / max [ms] | CPU summed | "
          + " | ".join(NODES) + " | databases / weights | NRMSE from db 3 |")
    print("|---|---|---|---|---|---|---|" + "---|" * len(NODES) + "---|---|")
    for r in rows:
        p50, p99, mx = r["desired_to_command"]
        cpu = r["cpu"]
        r["target_p99_ms"] = 2 * r["chunk"] * r["sample_time"] * 1e3
        print(f"| {r['sample_time'] * 1e3:g} ms | {r['chunk']} | {r['target_p99_ms']:g} ms | {r['rc']} | "
              f"{r['missing']} | {p50:.1f} / {p99:.1f} / {mx:.1f} | {np.nansum(list(cpu.values())):.1f} | "
              + " | ".join(f"{cpu.get(n, float('nan')):.1f}" for n in NODES)
              + f" | {r['databases']} / {r['weights']} | {r['nrmse_from_db3']:.4f} |", flush=True)
    (HERE / "ten_khz.json").write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1) + "\n")
    return 0 if all(r["rc"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
