# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Run the five-process loop from a bench script and watch its node processes (bench helper)."""
from __future__ import annotations

import pathlib
import subprocess
import threading
import time
from typing import Callable

from piezo_analysis import run_loop
from piezo_analysis.loop_processes import LoopConfig, loop_processes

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
            exe = pathlib.Path(cmd[0]).name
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
        log = self.out / "logs" / self.cfg.axes[0] / "planner.log"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (len(self.started) == len(loop_processes(self.cfg)) and log.exists()
                    and "starting at sample 0" in log.read_text(errors="replace")):
                return True
            time.sleep(0.02)
        return False
