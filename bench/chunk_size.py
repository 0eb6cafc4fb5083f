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
import pathlib
import shutil
import sys
import tempfile


from loop_probe import NODES, LoopProbe, latency_ms
from piezo_recordings.bag import read_loop_bag
from piezo_bringup.loop_processes import LoopConfig

def measure(seconds, chunk=10, rate_factor=1.0, sample_time=1e-3, database_size=1000, on_bag=None,
            composed=False, **loop_options):
    """One run of the loop; returns rc, missing samples, latencies [ms] and CPU [% of a core].

    ``composed``: every node in one process (``run_loop --composed``; its CPU under "loop_process").
    ``loop_options``: further :class:`LoopConfig` fields (a scan, its dynamics, the stage's parameters).

    ``on_bag(bag)``, if given, adds its dict of figures (read from the run's bag) to the result.
    """
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    out = pathlib.Path(tempfile.mkdtemp(prefix=f"loop-{chunk}-{rate_factor:g}-"))
    cfg = LoopConfig(bag=str(out / "bag"), duration=seconds, rate_factor=rate_factor, chunk_size=chunk,
                     sample_time=sample_time, database_size=database_size, composed=composed, **loop_options)
    cpu = {}
    probe = LoopProbe(cfg, out)

    rc = probe.run(probe.cpu_sampler(seconds, cpu))
    bag = read_loop_bag(out / "bag")
    result = {"seconds": seconds, "chunk": chunk, "rate_factor": rate_factor, "sample_time": sample_time, "rc": rc,
              "composed": composed,
              "missing": int(sum(t.missing.size for t in bag.tracks.values())),
              "desired_to_command": latency_ms(bag, "/x/desired", "/x/command"),
              "command_to_measured": latency_ms(bag, "/x/command", "/x/measured"),
              "desired_to_measured": latency_ms(bag, "/x/desired", "/x/measured"), "cpu": cpu,
              "databases": len(bag.databases), "weights": len(bag.weights), **(on_bag(bag) if on_bag else {})}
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
