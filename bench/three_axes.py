#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Three axes at once on these two cores (issue 18): samples lost per axis, latency, CPU per
process, and the highest rate factor without loss.

    python bench/three_axes.py [--seconds 20] [--rates 1,2,3,4] [--chunks 50,10]   (inside ``source env.sh``)

Each run is ``run_loop --axes x,y,z`` (set xyz, one stage, one recorder, per axis a planner,
compensator and identifier). CPU of each process in % of one core over 60 % of the run's
wall time from the first sample on (as bench/chunk_size.py); latency from a desired chunk to
the measured chunk of the same index as the recorder received them, p50/p99/max per axis.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import tempfile
import time

from loop_probe import LoopProbe, latency_ms
from piezo_recordings.bag import read_loop_bag
from piezo_bringup.loop_processes import LoopConfig

AXES = ("x", "y", "z")


def measure(seconds: float, rate_factor: float, chunk: int) -> dict:
    out = pathlib.Path(tempfile.mkdtemp(prefix=f"three-axes-{chunk}-{rate_factor:g}-"))
    cfg = LoopConfig(bag=str(out / "bag"), axes=AXES, trajectory_set="xyz", duration=seconds,
                     rate_factor=rate_factor, chunk_size=chunk)
    cpu = {}
    probe = LoopProbe(cfg, out)

    t0 = time.monotonic()
    rc = probe.run(probe.cpu_sampler(seconds, cpu))
    row = {"rate_factor": rate_factor, "chunk": chunk, "rc": rc, "wall_s": time.monotonic() - t0, "cpu": cpu}
    if rc == 0:
        row["missing"], row["latency_ms"] = {}, {}
        for axis in AXES:
            bag = read_loop_bag(out / "bag", axis)
            row["missing"][axis] = int(sum(t.missing.size for t in bag.tracks.values()))
            row["latency_ms"][axis] = latency_ms(bag, f"/{axis}/desired", f"/{axis}/measured")
    shutil.rmtree(out, ignore_errors=True)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    ap.add_argument("--rates", default="1,2,3,4")
    ap.add_argument("--chunks", default="50,10")
    args = ap.parse_args()
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rows = []
    for chunk in map(int, args.chunks.split(",")):
        for rate in map(float, args.rates.split(",")):
            row = measure(args.seconds, rate, chunk)
            rows.append(row)
            lost = row.get("missing", "run failed")
            print(json.dumps({k: row[k] for k in ("chunk", "rate_factor", "rc")}) + f" lost {lost}", flush=True)
            if row["rc"] != 0 or sum(row["missing"].values()):
                break                       # higher rates lose more: the limit is found
    print("\n| chunk | rate | samples lost x / y / z | desired→measured p50 / p99 / max [ms], x | CPU sum [% of one "
          "core] | CPU per process |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        lost = " / ".join(str(r["missing"][a]) for a in AXES) if "missing" in r else f"run failed (rc {r['rc']})"
        lat = " / ".join(f"{v:.1f}" for v in r["latency_ms"]["x"]) if "latency_ms" in r else "-"
        per = ", ".join(f"{n} {v:.0f}" for n, v in sorted(r["cpu"].items()))
        print(f"| {r['chunk']} | {r['rate_factor']:g} | {lost} | {lat} | {sum(r['cpu'].values()):.0f} | {per} |")
    lossless = [r for r in rows if r["rc"] == 0 and not sum(r["missing"].values())]
    for chunk in sorted({r["chunk"] for r in rows}):
        best = max((r["rate_factor"] for r in lossless if r["chunk"] == chunk), default=None)
        print(f"chunk {chunk}: highest rate factor without loss: {best if best is not None else 'none of those tried'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
