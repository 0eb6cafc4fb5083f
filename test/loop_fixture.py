# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Shared set-up of the system tests: the five-process loop on its own ROS domain, and its bag."""
import os
import pathlib

from piezo_analysis.bagfile import LoopBag, read_loop_bag
from piezo_analysis.loop_processes import LoopConfig
from piezo_analysis.run_loop import Restart, run

#: The system tests' run: 24 s of trajectory set B on the X axis at rate factor 2, N_k 1000, N_t 7.
SETTINGS = dict(axes=("x",), trajectory_set="b", duration=24.0, database_size=1000, window_size=7,
                rate_factor=2.0, seed=0)


def run_loop_and_read_bag(out: pathlib.Path, domain_id: int, restart: Restart | None = None, **changes
                          ) -> tuple[LoopBag, dict[str, str]]:
    """Run the loop into ``out`` (loopback only) and return its bag and each process's log.

    ``changes`` override SETTINGS (e.g. stage="unipolar"). Fails with the tail of every log
    if the loop did not finish cleanly (or the restart asked for did not happen).
    """
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    cfg = LoopConfig(bag=str(out / "bag"), **{**SETTINGS, **changes})
    rc = run(cfg, out / "logs", timeout=180.0, quiet=True, restart=restart)
    # Keyed by node: "stage", "recorder", "x/compensator", ...
    logs = {str(p.relative_to(out / "logs").with_suffix("")): p.read_text()
            for p in sorted((out / "logs").rglob("*.log"))}
    restarted = restart is None or restart.state == "restarted"
    assert rc == 0 and restarted, "\n".join(f"--- {name}\n{text[-2000:]}" for name, text in logs.items())
    return read_loop_bag(out / "bag", "x"), logs
