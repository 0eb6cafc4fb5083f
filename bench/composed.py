# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop's nodes composed in one process beside the separate processes (issue 29, item 7).

    python bench/composed.py [--seconds 30] [--chunks 10 50 200]   (inside ``source env.sh``; item 10 of bench/run.py)

For each chunk size, one axis at 1 kHz in real time, the five processes (``run_loop``) and then
the same nodes in one process on one executor (``run_loop --composed``), run side by side in one
call so that the machine's speed is the same for both; in chunks of 10 also both on rclpy's
EventsExecutor (``PIEZO_EXECUTOR=events``). Per run: CPU summed over the processes
[% of one core] over 60 % of the run from the planner's first sample, samples missing, y_d -> y
latency. Then py-spy on the composed process in chunks of 10 splits its CPU into waiting,
rclpy's executor, ``Publisher.publish`` and the project's code (``node_profile.summarise``):
where the CPU goes beyond the 20 % bound. Writes ``bench/composed.json``.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from unittest import mock

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from chunk_size import measure  # noqa: E402  (bench helper)
from loop_probe import POPEN, LoopProbe  # noqa: E402
from node_profile import summarise  # noqa: E402

from piezo_bringup.loop_processes import LoopConfig  # noqa: E402
from piezo_ros.node_support import EXECUTOR_VARIABLE  # noqa: E402

CHUNKS = (10, 50, 200)
#: The bound of issue 17 / 29 on the 1 kHz loop, summed over its processes [% of one core].
CPU_BOUND = 20.0


def measure_all(seconds: float = 30.0, chunks=CHUNKS, events_chunks=(10,)) -> list[dict]:
    """Per chunk size a run of the separate processes, then one of the composed process, on the
    default executor; then the same pair on the EventsExecutor for each of ``events_chunks``.
    """
    rows = []
    runs = [(c, "single") for c in chunks] + [(c, "events") for c in events_chunks]
    for chunk, executor in runs:
        for composed in (False, True):
            with mock.patch.dict(os.environ, {EXECUTOR_VARIABLE: executor}):
                r = measure(seconds, chunk, composed=composed)
            r["executor"] = executor
            r["cpu_summed"] = float(np.nansum(list(r["cpu"].values())))
            rows.append(r)
            print(f"chunk {chunk:3d} {'composed' if composed else 'separate'} ({executor}): {r['cpu_summed']:.1f} % "
                  f"of a core, rc {r['rc']}, {r['missing']} samples missing", flush=True)
    return rows


def profile(seconds: float = 20.0, chunk: int = 10, profile_s: float = 5.0) -> dict:
    """py-spy on the composed process (chunks of ``chunk``) once the planner has started."""
    from piezo_ros.testing import isolate_ros
    isolate_ros()
    out = pathlib.Path(tempfile.mkdtemp(prefix="composed-profile-"))
    cfg = LoopConfig(bag=str(out / "bag"), duration=seconds, chunk_size=chunk, composed=True)
    raw = out / "loop.txt"

    def attach(probe):
        probe.wait_for_first_sample()
        time.sleep(0.5)
        pid = probe.started[0][1].pid
        POPEN(["py-spy", "record", "--pid", str(pid), "--duration", str(int(profile_s)), "--format", "raw",
               "--output", str(raw), "--nonblocking"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).wait()

    rc = LoopProbe(cfg, out).run(attach)
    if not raw.exists():
        return {"rc": rc, "chunk": chunk, "profile_s": profile_s}
    return {"rc": rc, "chunk": chunk, "profile_s": profile_s, **summarise(raw), "top_self": top_self(raw)}


def top_self(raw: pathlib.Path, n: int = 6) -> list[tuple[str, float]]:
    """The ``n`` source lines with the most samples of their own, with their share of all samples."""
    own: collections.Counter = collections.Counter()
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if count.isdigit():
            own[stack.split(";")[-1]] += int(count)
    total = sum(own.values())
    return [(frame, count / total) for frame, count in own.most_common(n)]


def table(rows: list[dict]) -> list[str]:
    lines = ["| chunk | executor | processes | CPU summed [% of a core] | per process | missing | "
             "y_d→y p50 / p99 [ms] | rc |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        per = ", ".join(f"{n} {v:.1f}" for n, v in r["cpu"].items())
        p50, p99, _ = r["desired_to_measured"]
        lines.append(f"| {r['chunk']} | {r.get('executor', 'single')} | "
                     f"{'1 (composed)' if r['composed'] else len(r['cpu'])} | {r['cpu_summed']:.1f} | "
                     f"{per} | {r['missing']} | {p50:.1f} / {p99:.1f} | {r['rc']} |")
    return lines


def profile_lines(prof: dict) -> list[str]:
    if not prof.get("shares"):
        return [f"(no profile: rc {prof.get('rc')}; is py-spy installed and allowed to attach?)"]
    return [f"py-spy on the composed process (default executor), chunks of {prof['chunk']}, {prof['profile_s']:g} s "
            f"({prof['samples']} samples of it not waiting): "
            + ", ".join(f"{k} {100 * v:.0f} %" for k, v in prof["shares"].items()) + "; the lines with the most "
            "samples of their own: " + ", ".join(f"`{f}` {100 * v:.0f} %" for f, v in prof.get("top_self", [])) + "."]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--chunks", type=int, nargs="+", default=list(CHUNKS))
    args = ap.parse_args()
    results = {"rows": measure_all(args.seconds, args.chunks), "profile": profile()}
    (HERE / "composed.json").write_text(json.dumps(results, indent=1))
    print("\n".join(table(results["rows"]) + [""] + profile_lines(results["profile"])))


if __name__ == "__main__":
    main()
