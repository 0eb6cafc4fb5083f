# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 param set` in a running loop: the compensator's slew limit and an identifier option.

The loop runs in a thread; this process calls the `ros2` on PATH (ros2cli, or the pip
stand-in that calls the same SetParameters service) once the identifier has published
weights. The new slew limit must hold for every command from the sample the compensator
says it took effect at, and must have been exceeded before (so the test can fail).
"""
import re

import numpy as np
import pytest

from loop_fixture import SETTINGS, LoopInThread

SLEW = 20.0                                    # V/s: 0.02 V per sample at 1 kHz (shipped: 1000)


def param_set(loop: LoopInThread, node: str, name: str, value: str) -> str:
    """``ros2 param set NODE NAME VALUE``; its output.

    ros2param gives its new participant 5 s to discover the node's parameter services; on
    two cores busy with the loop that was once not enough (with four calls at once), so a
    timed-out discovery is tried again, at most three times -- what a user would do.
    """
    for _ in range(3):
        out = loop.ros2("param", "set", "--timeout", "10", node, name, value)
        if "Wait for service timed out" not in out:
            break
    return out


@pytest.fixture(scope="module")
def retuned_run(tmp_path_factory):
    loop = LoopInThread(tmp_path_factory.mktemp("live-parameters"))
    loop.wait_for("x/compensator", r"weights of database 3 \(window")
    answers = {"slew": param_set(loop, "/x/compensator", "slew_rate", str(SLEW)),
               "bad_slew": param_set(loop, "/x/compensator", "slew_rate", "-5.0"),
               "fixed": param_set(loop, "/x/compensator", "x_max", "9.0"),
               "forgetting": param_set(loop, "/x/identifier", "forgetting_factor", "0.95")}
    bag, logs = loop.finish()
    return bag, logs, answers


def test_a_new_slew_limit_holds_from_the_sample_it_took_effect_at(retuned_run):
    bag, logs, answers = retuned_run
    assert "Set parameter successful" in answers["slew"], answers["slew"]
    found = re.search(r"slew_rate 20 V/s from sample (\d+) on", logs["x/compensator"])
    assert found, logs["x/compensator"][-2000:]
    first = int(found.group(1))
    x = bag.tracks["/x/command"].values
    step = np.abs(np.diff(x))
    limit = SLEW * SETTINGS.get("sample_time", 1e-3)
    print(f"slew limit from sample {first}: largest step before {step[:first - 1].max():.4f} V, "
          f"after {step[first:].max():.4f} V (limit {limit} V)")
    assert step[:first - 1].max() > 2 * limit        # the shipped limit let larger steps through
    assert step[first:].max() <= limit + 1e-12
    assert bag.tracks["/x/command"].missing.size == 0


def test_refused_changes_say_why_and_an_identifier_option_is_retuned(retuned_run):
    _, logs, answers = retuned_run
    assert "Setting parameter failed" in answers["bad_slew"] and "slew_rate" in answers["bad_slew"]
    assert "Setting parameter failed" in answers["fixed"] and "read-only parameter: x_max" in answers["fixed"]
    assert "Set parameter successful" in answers["forgetting"], answers["forgetting"]
    assert "retuned: forgetting_factor = 0.95" in logs["x/identifier"]
