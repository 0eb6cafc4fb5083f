# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop in real time beside four CPU-bound processes on a 2-core machine: no sample lost.

The shorter version (12 s) of `python bench/load.py` (60 s, 0-5 busy processes; docs/benchmarks.md).
"""
import subprocess
import sys
import time

import pytest

from loop_fixture import run_loop_and_read_bag

BUSY = 4
DURATION = 12.0


@pytest.fixture(scope="module")
def loaded_run(tmp_path_factory):
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(BUSY)]
    try:
        time.sleep(1.0)
        return run_loop_and_read_bag(tmp_path_factory.mktemp("load"), duration=DURATION,
                                     rate_factor=1.0)
    finally:
        for h in hogs:
            h.kill()
            h.wait()


def test_no_sample_is_lost_beside_four_busy_processes(loaded_run):
    bag, logs = loaded_run
    for topic in ("/x/desired", "/x/command", "/x/measured"):
        assert bag.tracks[topic].missing.size == 0, (topic, bag.tracks[topic].missing[:10])
    assert [first for _, first, _ in bag.databases] == list(range(0, int(DURATION * 1000), 1000))
    assert not any("Traceback" in text for text in logs.values())
