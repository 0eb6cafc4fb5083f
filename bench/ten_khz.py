# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop at 10 kHz in real time (issue 17, item 3): T_s = 0.1 ms, 60 s, one axis.

    python bench/ten_khz.py [--seconds 60] [--all]   (inside ``source env.sh``; part of bench/run.py)

Runs of the five processes (``RUNS``): 10 kHz (``run_loop --sample-time 0.0001``, N_k 4000)
in chunks of 100, and 1 kHz in chunks of 200 beside it (``--all``: also 10 kHz in chunks of
200 and 1 kHz in chunks of 10). Per run: samples
missing in the bag, y_d -> x latency (desired -> command as the recorder received them) p50
/ p99 / max against the target of two chunk periods, CPU per process over 60 % of the run,
databases and weight messages, and the tracking NRMSE from database 3 on. Writes
``bench/ten_khz.json``.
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

from piezo_bringup.tracking_report import nrmse_measured  # noqa: E402


def tracking(database_size):
    def figures(bag):
        y_d, y = bag.tracks["/x/desired"].values, bag.tracks["/x/measured"].values
        n = min(y_d.shape[0], y.shape[0])
        k0 = 3 * database_size
        return {"nrmse_from_db3": nrmse_measured(y_d[k0:n], y[k0:n]) if n > k0 else float("nan")}
    return figures


#: The runs: (sample time [s], chunk, N_k). 10 kHz in chunks of 100 (the target: p99 within two chunk
#: periods, 20 ms) and 1 kHz in chunks of 200 (the CPU target); 1 kHz in chunks of 10, the default,
#: is item 4 of bench/run.py. ``--all`` adds 10 kHz in chunks of 200 and 1 kHz in chunks of 10.
RUNS = ((1e-4, 100, 4000), (1e-3, 200, 1000))
MORE_RUNS = ((1e-4, 200, 4000), (1e-3, 10, 1000))


def measure_all(seconds: float = 60.0, runs=RUNS) -> list[dict]:
    """One loop run per entry of ``runs``; each row also has its target p99 (two chunk periods)."""
    rows = []
    for sample_time, chunk, n_k in runs:
        r = measure(seconds, chunk, 1.0, sample_time, n_k, tracking(n_k))
        r["target_p99_ms"] = 2 * chunk * sample_time * 1e3
        r["cpu_summed"] = float(np.nansum(list(r["cpu"].values())))
        rows.append(r)
    return rows


def table(rows: list[dict]) -> list[str]:
    lines = ["| T_s | chunk | target p99 | rc | missing | y_d->x p50 / p99 / max [ms] | CPU summed | "
             + " | ".join(NODES) + " | databases / weights | NRMSE from db 3 |",
             "|---|---|---|---|---|---|---|" + "---|" * len(NODES) + "---|---|"]
    for r in rows:
        p50, p99, mx = r["desired_to_command"]
        cpu = r["cpu"]
        lines.append(f"| {r['sample_time'] * 1e3:g} ms | {r['chunk']} | {r['target_p99_ms']:g} ms | {r['rc']} | "
                     f"{r['missing']} | {p50:.1f} / {p99:.1f} / {mx:.1f} | {r['cpu_summed']:.1f} | "
                     + " | ".join(f"{cpu.get(n, float('nan')):.1f}" for n in NODES)
                     + f" | {r['databases']} / {r['weights']} | {r['nrmse_from_db3']:.4f} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--all", action="store_true", help="also 10 kHz in chunks of 200 and 1 kHz in chunks of 10")
    args = ap.parse_args()
    rows = measure_all(args.seconds, RUNS + (MORE_RUNS if args.all else ()))
    print(f"{args.seconds:g} s in real time, one axis; CPU in % of one core over 60 % of the run")
    print("\n".join(table(rows)))
    (HERE / "ten_khz.json").write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1) + "\n")
    return 0 if all(r["rc"] == 0 for r in rows) else 1

if __name__ == "__main__":
    sys.exit(main())
