# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Run the five-process loop from a bench script and watch its node processes (bench helper)."""
from __future__ import annotations

import os
import pathlib
import subprocess
import threading
import time
from typing import Callable

import numpy as np

from piezo_bringup import run_loop
from piezo_bringup.loop_processes import LoopConfig, loop_processes

TICKS = os.sysconf("SC_CLK_TCK")
NODES = ("stage", "identifier", "compensator", "recorder", "planner")
#: The unpatched Popen, for helpers (py-spy) started while the loop runs.
POPEN = subprocess.Popen


class LoopProbe:
    """``run_loop.run`` with the node processes it starts recorded as ``(name, Popen)``.

    ``watch`` runs in a thread beside the loop; ``finished`` is set when the loop returns.
    """

    def __init__(self, cfg: LoopConfig, out: pathlib.Path):
        self.cfg, self.out = cfg, out
        self.started: list[tuple[str, subprocess.Popen]] = []
        self.finished = threading.Event()

    def run(self, watch: Callable[["LoopProbe"], None] | None = None, **run_kwargs) -> int:
        def tracking_popen(*args, **kwargs):
            process = POPEN(*args, **kwargs)
            cmd = args[0]                                   # [<prefix>/lib/PKG/EXE, --ros-args, ...]
            namespace = next((a.split(":=", 1)[1] for a in cmd if str(a).startswith("__ns:=")), "/")
            exe = pathlib.Path(cmd[0]).name             # (a composed loop: "loop_process", every node)
            # One axis: the node's name (as NODES); several: with its axis (x/compensator).
            several = len(self.cfg.axes) > 1 and namespace != "/"
            self.started.append((f"{namespace.strip('/')}/{exe}" if several else exe, process))
            return process

        watcher = threading.Thread(target=watch, args=(self,), daemon=True) if watch else None
        run_loop.subprocess.Popen = tracking_popen
        try:
            if watcher:
                watcher.start()
            return run_loop.run(self.cfg, self.out / "logs", quiet=True, **run_kwargs)
        finally:
            run_loop.subprocess.Popen = POPEN
            self.finished.set()
            if watcher:
                watcher.join(timeout=30)

    def wait_for_first_sample(self, timeout: float = 120.0) -> bool:
        """Block until every node runs and the planner has published sample 0 (after discovery
        and its start delay), so that measurements skip the idle start-up.
        """
        if self.cfg.composed:               # one process, one log (piezo_bringup loop_process)
            log, processes = self.out / "logs" / "loop.log", 1
        else:
            log, processes = self.out / "logs" / self.cfg.axes[0] / "planner.log", len(loop_processes(self.cfg))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (len(self.started) == processes and log.exists()
                    and "starting at sample 0" in log.read_text(errors="replace")):
                return True
            time.sleep(0.02)
        return False

    def cpu_sampler(self, seconds: float, cpu: dict) -> Callable[["LoopProbe"], None]:
        """A ``watch`` for :meth:`run` that fills ``cpu`` with each process's CPU [% of one core],
        measured from the planner's first sample over 60 % of the run's wall time (the
        start-up, idle at high rate factors, is not the loop's load).
        """
        def sample(probe):
            probe.wait_for_first_sample()
            wall = seconds / self.cfg.rate_factor
            time.sleep(min(1.0, 0.1 * wall))
            t0 = time.monotonic()
            first = {n: cpu_seconds(p.pid) for n, p in probe.started}
            time.sleep(max(0.2, 0.6 * wall))
            dt = time.monotonic() - t0
            for n, p in probe.started:
                a, b = first[n], cpu_seconds(p.pid)
                cpu[n] = float("nan") if a is None or b is None else 100 * (b - a) / dt
        return sample


def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` [s], or None if it is gone."""
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS
    except (FileNotFoundError, ProcessLookupError):
        return None


def latency_ms(bag, a: str, b: str) -> list[float]:
    """p50, p99 and max [ms] from a chunk on topic ``a`` to the chunk of the same index on ``b``
    (as the recorder received them): a single stall of the machine shows in the max (and,
    if it is long enough to hold 1 % of the samples, in the p99).
    """
    ta, tb = bag.tracks[a].stamps_ns, bag.tracks[b].stamps_ns
    lat = np.array([(tb[k] - ta[k]) / 1e6 for k in ta if k in tb])
    return [float(np.percentile(lat, 50)), float(np.percentile(lat, 99)), float(lat.max())]
