#!/usr/bin/env python3
"""Measure the loop at 1 kHz real time for several chunk sizes (samples per message).

For each size: CPU share of every node process, samples missing in the bag, and the
latency from a desired chunk to the measured chunk with the same first index, both as the
recorder received them. Usage (inside `source env.sh`): python bench/chunk_size.py [SECONDS]
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from piezo_analysis import run_loop
from piezo_analysis.bagfile import read_loop_bag
from piezo_analysis.loop_processes import LoopConfig

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid):
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS
    except (FileNotFoundError, ProcessLookupError):
        return None


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    os.environ.setdefault("ROS_DOMAIN_ID", "79")
    rows = []
    for chunk in [int(c) for c in sys.argv[2:]] or (1, 5, 10, 50):
        out = pathlib.Path(tempfile.mkdtemp(prefix=f"chunk{chunk}-"))
        cfg = LoopConfig(bag=str(out / "bag"), duration=seconds, rate_factor=1.0, chunk_size=chunk)
        samples = {}
        popen = subprocess.Popen
        started = []

        def tracking_popen(*a, **k):
            p = popen(*a, **k)
            started.append((a[0][3], p))
            return p

        run_loop.subprocess.Popen = tracking_popen

        def sample_cpu():
            t0 = None
            while not started or len(started) < 5:
                time.sleep(0.05)
            time.sleep(2.0)                     # skip start-up
            t0 = time.monotonic()
            first = {n: cpu_seconds(p.pid) for n, p in started}
            time.sleep(max(1.0, seconds - 3.0))
            dt = time.monotonic() - t0
            for n, p in started:
                a, b = first[n], cpu_seconds(p.pid)
                samples[n] = None if a is None or b is None else 100 * (b - a) / dt

        sampler = threading.Thread(target=sample_cpu, daemon=True)
        sampler.start()
        rc = run_loop.run(cfg, out / "logs", quiet=True)
        run_loop.subprocess.Popen = popen
        sampler.join(timeout=1)
        bag = read_loop_bag(out / "bag")
        d, m = bag.tracks["/x/desired"], bag.tracks["/x/measured"]
        lat = np.array([(m.stamps_ns[k] - d.stamps_ns[k]) / 1e6 for k in d.stamps_ns if k in m.stamps_ns])
        missing = sum(t.missing.size for t in bag.tracks.values())
        for topic, t in bag.tracks.items():
            if t.missing.size:
                print(f"chunk {chunk}: {topic} misses {t.missing.size} samples, first {t.missing[:5]}", flush=True)
        rows.append((chunk, rc, missing, np.percentile(lat, 50), np.percentile(lat, 99), samples))
        shutil.rmtree(out, ignore_errors=True)
    print(f"{seconds:g} s per size at 1 kHz, rate factor 1; CPU in % of one core")
    print("chunk  rc  missing  latency p50/p99 [ms]  " + "  ".join(f"{n:>11}" for n in
                                                              ("stage", "identifier", "compensator", "recorder", "planner")))
    for chunk, rc, missing, p50, p99, cpu in rows:
        print(f"{chunk:5d}  {rc:2d}  {missing:7d}  {p50:8.2f} / {p99:7.2f}     " + "  ".join(
            f"{cpu.get(n, float('nan')):11.1f}" for n in ("stage", "identifier", "compensator", "recorder", "planner")))


if __name__ == "__main__":
    main()
