#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Where the node processes spend their CPU: py-spy on the running loop (issue 6, item 4).

Runs the five-process loop (set B, chunks of 10) at a rate factor, attaches py-spy to the
stage, compensator and recorder for a few seconds once the planner has started, and
splits each process's samples into: waiting in the executor (idle), rclpy's executor
bookkeeping, Publisher.publish (serialisation + the DDS write), and the project's own code.
Usage (inside `source env.sh`): python bench/node_profile.py [RATE [SECONDS]]
"""
from __future__ import annotations

import collections
import json
import pathlib
import subprocess
import sys
import tempfile
import time

from loop_probe import POPEN, LoopProbe
from piezo_bringup.loop_processes import LoopConfig

PROFILED = ("stage", "compensator", "recorder")


def _idle_location() -> str:
    """py-spy's location of the executor blocking in its wait set (found in rclpy's source)."""
    import rclpy.executors
    lines = pathlib.Path(rclpy.executors.__file__).read_text().splitlines()
    line = next(i for i, text in enumerate(lines, start=1) if "wait_set.wait(" in text)
    return f"(rclpy/executors.py:{line})"


IDLE_LOCATION = _idle_location()


def _classify(frames: list[str]) -> str:
    if frames[-1].endswith(IDLE_LOCATION):
        return "idle (waiting for messages)"
    if any(f.startswith("Publisher.publish ") for f in frames):
        return "Publisher.publish"
    if any(("piezo_" in f or "/piezo" in f) and "rclpy" not in f for f in frames[-3:]):
        return "project code"
    return "rclpy executor and callbacks' glue"


def summarise(raw: pathlib.Path) -> dict:
    shares: collections.Counter = collections.Counter()
    total = 0
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if not count.isdigit():
            continue
        total += int(count)
        shares[_classify(stack.split(";"))] += int(count)
    return {"samples": total, "shares": {k: v / total for k, v in shares.most_common()}} if total else {}


def measure(rate_factor: float = 5.0, seconds: float = 40.0, profile_s: float = 5.0) -> dict:
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    out = pathlib.Path(tempfile.mkdtemp(prefix="node-profile-"))
    cfg = LoopConfig(bag=str(out / "bag"), duration=seconds, rate_factor=rate_factor, chunk_size=10)
    probe = LoopProbe(cfg, out)

    def attach(probe):
        probe.wait_for_first_sample()
        time.sleep(0.5)
        spies = [POPEN(["py-spy", "record", "--pid", str(p.pid), "--duration", str(int(profile_s)), "--format", "raw",
                        "--output", str(out / f"{name}.txt"), "--nonblocking"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                 for name, p in probe.started if name in PROFILED]
        for spy in spies:
            spy.wait()

    rc = probe.run(attach)
    nodes = {name: summarise(out / f"{name}.txt") for name in PROFILED if (out / f"{name}.txt").exists()}
    return {"rc": rc, "rate_factor": rate_factor, "profile_s": profile_s, "nodes": nodes}


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:]]
    print(json.dumps(measure(*args), indent=1))
