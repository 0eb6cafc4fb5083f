# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop at 1 kHz beside CPU-bound processes: samples lost per topic (issue 14).

    python bench/load.py [--busy 0,2,4,5] [--duration 60] [--out DIR]     (inside ``source env.sh``)

For each count b: b busy-loop processes (pure Python, ``while True: pass``) start first,
then ``run_loop`` runs set B on the X axis in real time (rate factor 1); the busy loops
are stopped after it. Prints per run the samples missing on desired, command and measured,
the compensator's loss counters from its last /diagnostics, the tracking NRMSE from
database 3 on (over the measured samples) and the wall time.
"""
from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

from piezo_recordings.bag import read_loop_bag
from piezo_bringup.loop_processes import LoopConfig
from piezo_bringup.run_loop import run
from piezo_bringup.tracking_report import report_from_bag

BUSY = [sys.executable, "-c", "while True: pass"]


def one_run(busy: int, duration: float, out: pathlib.Path) -> dict:
    hogs = [subprocess.Popen(BUSY) for _ in range(busy)]
    try:
        time.sleep(1.0)
        cfg = LoopConfig(bag=str(out / "bag"), duration=duration, rate_factor=1.0, seed=0)
        t0 = time.monotonic()
        rc = run(cfg, out / "logs", quiet=True)
        wall = time.monotonic() - t0
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    row = {"busy": busy, "rc": rc, "wall_s": wall}
    if rc == 0:
        bag = read_loop_bag(out / "bag", "x")
        row["missing"] = {t.split("/")[-1]: int(tr.missing.size) for t, tr in bag.tracks.items()}
        report = report_from_bag(bag, "x", 1000, seed=0)
        row["nrmse_from_db3"] = report.nrmse(3)
        row["databases"] = len(bag.databases)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--busy", default="0,2,4,5")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--out", type=pathlib.Path, default=None)
    args = ap.parse_args()
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    base = args.out or pathlib.Path(tempfile.mkdtemp(prefix="piezo-load-"))
    print("| busy processes | desired / command / measured missing | databases | NRMSE from db 3 | wall |")
    print("|---|---|---|---|---|")
    rows = []
    for busy in (int(b) for b in args.busy.split(",")):
        row = one_run(busy, args.duration, base / f"busy{busy}")
        rows.append(row)
        if row["rc"] != 0:
            logs = base / f"busy{busy}"
            print(f"| {busy} | run failed (rc {row['rc']}, logs in {logs}) | | | {row['wall_s']:.0f} s |")
            continue
        m = row["missing"]
        print(f"| {busy} | {m['desired']} / {m['command']} / {m['measured']} | {row['databases']} | "
              f"{row['nrmse_from_db3']:.4f} | {row['wall_s']:.0f} s |", flush=True)
    return 0 if all(r["rc"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
