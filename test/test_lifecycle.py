# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 lifecycle set` in a running loop: the compensator deactivated, then activated again.

Compensator, identifier and stage are lifecycle nodes that configure and activate
themselves (``autostart``). Deactivated, the compensator commands nothing and the amplifier
holds its input; activated again, it continues at the live sample from the held input. The
loop runs in a thread; this process calls the `ros2` on PATH (ros2lifecycle, or the pip
stand-in that calls the same lifecycle services).
"""
import os
import re
import subprocess
import threading
import time

import numpy as np
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag

DOMAIN_ID = 84
DURATION = 40.0                       # simulated s (20 s at rate 2): the four calls take 5-10 s while inactive
SLEW_STEP = 1.0                       # compensator.yaml: 1000 V/s at T_s = 1 ms


def lifecycle(*args: str) -> str:
    env = {**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    done = subprocess.run(["ros2", "lifecycle", *args], env=env, text=True, capture_output=True, timeout=60)
    return done.stdout + done.stderr


@pytest.fixture(scope="module")
def paused_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lifecycle")
    result = {}
    loop = threading.Thread(target=lambda: result.update(run=run_loop_and_read_bag(out, domain_id=DOMAIN_ID,
                                                                                    duration=DURATION)))
    loop.start()
    log = out / "logs" / "x" / "compensator.log"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and loop.is_alive():
        if log.exists() and re.search(r"weights of database 3 \(window", log.read_text()):
            break
        time.sleep(0.1)
    assert loop.is_alive(), f"the loop ended before the weights of database 3 were in {log}"
    started = time.monotonic()
    answers = {"state": lifecycle("get", "/x/compensator"), "deactivate": lifecycle("set", "/x/compensator",
                                                                                      "deactivate")}
    answers["inactive"] = lifecycle("get", "/x/compensator")
    answers["cleanup"] = lifecycle("set", "/x/compensator", "cleanup")
    answers["activate"] = lifecycle("set", "/x/compensator", "activate")
    print(f"four lifecycle calls in {time.monotonic() - started:.1f} s")
    assert loop.is_alive(), "the loop ended before the compensator was active again"
    loop.join()
    assert "run" in result, "the loop did not finish (see the assertion above in the thread's output)"
    bag, logs = result["run"]
    return bag, logs, answers


def test_the_transitions_are_answered_as_ros2lifecycle_does(paused_run):
    _, logs, answers = paused_run
    assert answers["state"].strip() == "active [3]", answers
    assert answers["deactivate"].strip() == "Transitioning successful", answers
    assert answers["inactive"].strip() == "inactive [2]", answers
    assert answers["cleanup"].strip() == "Transitioning failed", answers        # refused: restart the node
    assert answers["activate"].strip() == "Transitioning successful", answers
    assert "inactive: desired samples are not commanded" in logs["x/compensator"]


def test_while_inactive_the_amplifier_holds_and_the_loop_goes_on_after(paused_run):
    bag, _, _ = paused_run
    missing = bag.tracks["/x/command"].missing
    print(f"samples without a command: {missing.size}" + (f" ({missing[0]}..{missing[-1]})" if missing.size else ""))
    # One block (the time it was inactive), unmeasured too; nothing lost on the planner's side.
    assert missing.size and np.all(np.diff(missing) == 1) and missing[0] >= 3 * SETTINGS["database_size"]
    np.testing.assert_array_equal(bag.tracks["/x/measured"].missing, missing)
    assert bag.tracks["/x/desired"].missing.size == 0
    x = bag.tracks["/x/command"].values
    assert abs(x[missing[-1] + 1] - x[missing[0] - 1]) <= SLEW_STEP + 1e-9       # from the held input
    # Databases go on after the pause, and weights with them.
    after = int(missing[-1]) // SETTINGS["database_size"] + 1
    assert {i for i, _, _ in bag.databases} >= set(range(after, int(DURATION * 1000) // SETTINGS["database_size"]))
