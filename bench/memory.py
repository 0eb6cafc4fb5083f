#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Peak RSS of every node process over a 10-minute tracking run, and whether it grows.

Runs the five-process loop for 600 simulated seconds (set B, N_k 1000, N_t 7) at a rate
factor (default 5: two minutes of wall time), samples VmRSS of each process every second
and reports the RSS after the first tenth of the run, at the end, the peak and the growth
over the last nine tenths and over the second half. The transient_local histories fill
by design in the first 100 s (qos.py: 1000 chunks, 10 s; 100 databases, 100 s at N_k 1000),
so growth after that is what would be a leak. Usage (inside `source env.sh`): python bench/memory.py [SECONDS [RATE]]
"""
import json
import pathlib
import sys
import tempfile
import time

from loop_probe import NODES, LoopProbe
from piezo_bringup.loop_processes import LoopConfig


def rss_mib(pid):
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (FileNotFoundError, ProcessLookupError):
        pass
    return None


def measure(seconds=600.0, rate_factor=5.0):
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    out = pathlib.Path(tempfile.mkdtemp(prefix="loop-memory-"))
    cfg = LoopConfig(bag=str(out / "bag"), duration=seconds, rate_factor=rate_factor, window_size=7)
    samples = {n: [] for n in NODES}
    probe = LoopProbe(cfg, out)

    def sample(probe):
        while not probe.finished.is_set():
            t = time.monotonic()
            for name, p in probe.started:
                r = rss_mib(p.pid)
                if r is not None:
                    samples[name].append((t, r))
            probe.finished.wait(1.0)

    rc = probe.run(sample, timeout=seconds / rate_factor * 2 + 120)
    result = {"rc": rc, "simulated_s": seconds, "rate_factor": rate_factor, "nodes": {}}
    for name, s in samples.items():
        if len(s) < 10:
            continue
        t0, t1 = s[0][0], s[-1][0]
        after_tenth = [r for t, r in s if t >= t0 + 0.1 * (t1 - t0)]
        second_half = [r for t, r in s if t >= t0 + 0.5 * (t1 - t0)]
        result["nodes"][name] = {"rss_after_tenth_mib": after_tenth[0], "rss_end_mib": s[-1][1],
                                 "peak_mib": max(r for _, r in s), "growth_mib": s[-1][1] - after_tenth[0],
                                 "growth_second_half_mib": s[-1][1] - second_half[0]}
    return result


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:]]
    print(json.dumps(measure(*args), indent=1))
