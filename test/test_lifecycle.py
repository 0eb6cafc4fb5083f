# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 lifecycle set` in a running loop: the compensator deactivated, then activated again.

Compensator, identifier and stage are lifecycle nodes that configure and activate
themselves (``autostart``). Deactivated, the compensator commands nothing and the amplifier
holds its input; activated again, it continues at the live sample from the held input. The
loop runs in a thread; this process calls the `ros2` on PATH (ros2lifecycle, or the pip
stand-in that calls the same lifecycle services).
"""
import time

import numpy as np
import pytest

from loop_fixture import SETTINGS, LoopInThread

SLEW_STEP = 1.0                       # compensator.yaml: 1000 V/s at T_s = 1 ms


def lifecycle(loop: LoopInThread, *args: str) -> str:
    """``ros2 lifecycle VERB --spin-time 2 ARGS``: 2 s for discovery instead of ros2cli's 0.5 s (a
    CI run beside the loop once took longer than that to see the node), tried again on a miss.
    """
    verb, rest = args[0], args[1:]
    for _ in range(3):
        out = loop.ros2("lifecycle", verb, "--spin-time", "2", *rest)
        if "Node not found" not in out:
            break
    return out


@pytest.fixture(scope="module")
def paused_run(tmp_path_factory):
    loop = LoopInThread(tmp_path_factory.mktemp("lifecycle"))
    loop.wait_for("x/compensator", r"weights of database 3 \(window")
    started = time.monotonic()
    answers = {"state": lifecycle(loop, "get", "/x/compensator"),
               "deactivate": lifecycle(loop, "set", "/x/compensator", "deactivate"),
               "inactive": lifecycle(loop, "get", "/x/compensator"),
               "cleanup": lifecycle(loop, "set", "/x/compensator", "cleanup"),
               "activate": lifecycle(loop, "set", "/x/compensator", "activate")}
    print(f"five lifecycle calls in {time.monotonic() - started:.1f} s")
    bag, logs = loop.finish()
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
    # Databases go on after the pause until the loop was stopped (four logged databases later;
    # the last complete one may have been on its way at the stop).
    n_k = SETTINGS["database_size"]
    after, last = int(missing[-1]) // n_k + 1, x.shape[0] // n_k - 1
    resumed = sorted(i for i, _, _ in bag.databases if i >= after - 1)
    print(f"databases after the pause: {resumed}, samples {x.shape[0]}")
    assert last - after >= 3 and {i for i, _, _ in bag.databases} >= set(range(after, last)), bag.databases
