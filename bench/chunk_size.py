#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Measure the ROS loop for several chunk sizes (samples per message), or one configuration.

For each run: samples missing in the bag, latency desired -> command and command -> measured
for chunks with the same first index (as the recorder received them, so both include one
hop to the recorder), and the CPU share of every node process over 60 % of the run from the
planner's first sample.
Usage (inside `source env.sh`): python bench/chunk_size.py [SECONDS [CHUNK ...]]
"""
import os
import pathlib
import shutil
import sys
import tempfile
import time

import numpy as np

from loop_probe import NODES, LoopProbe
from piezo_analysis.bagfile import read_loop_bag
from piezo_analysis.loop_processes import LoopConfig

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid):
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS
    except (FileNotFoundError, ProcessLookupError):
        return None


def _latency(bag, a, b):
    ta, tb = bag.tracks[a].stamps_ns, bag.tracks[b].stamps_ns
    lat = np.array([(tb[k] - ta[k]) / 1e6 for k in ta if k in tb])
    # p50, p99, max [ms]: a single stall of the machine shows in the max (and, if it is long
    # enough to hold 1 % of the samples, in the p99).
    return [float(np.percentile(lat, 50)), float(np.percentile(lat, 99)), float(lat.max())]


def measure(seconds, chunk=10, rate_factor=1.0):
    """One run of the loop; returns rc, missing samples, latencies [ms] and CPU [% of a core]."""
    os.environ.setdefault("ROS_DOMAIN_ID", "79")
    out = pathlib.Path(tempfile.mkdtemp(prefix=f"loop-{chunk}-{rate_factor:g}-"))
    cfg = LoopConfig(bag=str(out / "bag"), duration=seconds, rate_factor=rate_factor, chunk_size=chunk)
    cpu = {}
    probe = LoopProbe(cfg, out)

    def sample_cpu(probe):
        # From the planner's first sample over 60 % of the run's wall time: the start-up,
        # idle at high rate factors, is not the loop's load.
        probe.wait_for_first_sample()
        wall = seconds / rate_factor
        time.sleep(min(1.0, 0.1 * wall))
        t0 = time.monotonic()
        first = {n: cpu_seconds(p.pid) for n, p in probe.started}
        time.sleep(max(0.2, 0.6 * wall))
        dt = time.monotonic() - t0
        for n, p in probe.started:
            a, b = first[n], cpu_seconds(p.pid)
            cpu[n] = float("nan") if a is None or b is None else 100 * (b - a) / dt

    rc = probe.run(sample_cpu)
    bag = read_loop_bag(out / "bag")
    result = {"seconds": seconds, "chunk": chunk, "rate_factor": rate_factor, "rc": rc,
              "missing": int(sum(t.missing.size for t in bag.tracks.values())),
              "desired_to_command": _latency(bag, "/x/desired", "/x/command"),
              "command_to_measured": _latency(bag, "/x/command", "/x/measured"),
              "desired_to_measured": _latency(bag, "/x/desired", "/x/measured"), "cpu": cpu}
    for topic, t in bag.tracks.items():
        if t.missing.size:
            print(f"chunk {chunk}: {topic} misses {t.missing.size} samples, first {t.missing[:5]}", flush=True)
    shutil.rmtree(out, ignore_errors=True)
    return result


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    chunks = [int(c) for c in sys.argv[2:]] or (1, 5, 10, 50)
    rows = [measure(seconds, chunk) for chunk in chunks]
    print(f"{seconds:g} s per size at 1 kHz, rate factor 1; CPU in % of one core")
    print("chunk  rc  missing  latency p50/p99 [ms]  " + "  ".join(f"{n:>11}" for n in NODES))
    for r in rows:
        p50, p99, _ = r["desired_to_measured"]
        print(f"{r['chunk']:5d}  {r['rc']:2d}  {r['missing']:7d}  {p50:8.2f} / {p99:7.2f}     "
              + "  ".join(f"{r['cpu'].get(n, float('nan')):11.1f}" for n in NODES))


if __name__ == "__main__":
    main()
