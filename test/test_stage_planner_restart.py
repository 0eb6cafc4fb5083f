# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The stage and the planner SIGKILLed mid-run (their process groups) and started again.

Stage: the compensator goes on commanding; the new stage does not answer the command history
its topic replays (those samples' time has passed, the amplifier held its input) and starts
at the first live command, from the actuator state its predecessor recorded (``state_file``:
a real actuator keeps its state through a driver restart) with the outage simulated as the
input held, which it reports (held_input) so that the compensator's operator memory follows.
So one block of samples is not measured, none is measured twice, and tracking goes on.

Planner: the new planner reads from the compensator's live ``/diagnostics`` (``samples``: the
next sample it will command) where to resume and continues with that sample; the trajectory goes on where it stopped, no
sample is lost or repeated on any stream, every database is whole (the simulated plant's
time stood still), and the loop stays compensated.
"""
import numpy as np
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag
from piezo_bringup.run_loop import Restart
from piezo_bringup.tracking_report import report_from_bag

N_K = SETTINGS["database_size"]
N_SAMPLES = int(SETTINGS["duration"] * 1000)
# In the compensator's log: database 5's weights arrived (taken or held back by the gate).
KILL_AFTER = r"weights of database 5 (\(window|held back)"
DOWN_S = 1.0              # wall seconds, plus the new node's start-up (imports, compiled kernels)


@pytest.fixture(scope="module")
def stage_restarted(tmp_path_factory):
    # In real time: the compensator (feedforward) goes on commanding while the stage is down,
    # and on a slow machine the new stage's start-up alone took 10 s, longer than the rest of
    # a run at rate factor 2.
    return run_loop_and_read_bag(tmp_path_factory.mktemp("stage-restart"), rate_factor=1.0,
                                 restart=Restart("stage", KILL_AFTER, DOWN_S, watch="x/compensator"))


@pytest.fixture(scope="module")
def planner_restarted(tmp_path_factory):
    return run_loop_and_read_bag(tmp_path_factory.mktemp("planner-restart"),
                                 restart=Restart("x/planner", KILL_AFTER, DOWN_S, watch="x/compensator"))


def test_stage_restart_loses_one_block_of_measurements_and_replays_none(stage_restarted):
    bag, logs = stage_restarted
    assert bag.tracks["/x/desired"].missing.size == 0 and bag.tracks["/x/command"].missing.size == 0
    missing = bag.tracks["/x/measured"].missing
    print(f"measured missing: {missing.size} ({missing[:1]}..{missing[-1:]}); duplicates {bag.duplicates}")
    assert missing.size and np.all(np.diff(missing) == 1) and missing[0] >= 6 * N_K
    assert bag.duplicates.get("/x/measured", 0) == 0
    restarted = logs["stage"].split("restarted by run_loop", 1)[1]
    assert "not simulated" in restarted and "resuming the actuator's state" in restarted


def test_stage_restart_tracking_recovers(stage_restarted):
    bag, _ = stage_restarted
    report = report_from_bag(bag, "x", N_K, seed=0)
    per_db = report.per_database(report.y)
    resumed_db = int(bag.tracks["/x/measured"].missing[-1]) // N_K + 1
    print(f"per database after the restart (from {resumed_db}): {np.round(per_db[resumed_db:], 4)}")
    # From two databases after the restart on, compensating as before it: at least 15x below
    # the same trajectory uncompensated (measured 67-126x in four runs, 2026-12-17). Two
    # things made it so: the restarted stage keeps the actuator's state (state_file; relaxed,
    # the databases stayed at 0.05-0.36 in one run of three and one reached 6.7 in a CI run),
    # and the compensator's operator memory follows the input held through the outage (the
    # stage's held_input report; without it 2.4-22x in five runs: the inverse remembered
    # excursions the actuator never made, and the identifier started databases from them).
    k0 = (resumed_db + 2) * N_K
    measured = np.isfinite(report.y[k0:])
    rms = lambda y: np.sqrt(np.mean((y[k0:][measured] - report.y_desired[k0:][measured]) ** 2))   # noqa: E731
    print(f"after the restart: {rms(report.y):.5f} vs uncompensated {rms(report.y_uncompensated):.5f} "
          f"(factor {rms(report.y_uncompensated) / rms(report.y):.1f})")
    assert rms(report.y) < rms(report.y_uncompensated) / 15, (rms(report.y), rms(report.y_uncompensated))


def test_planner_restart_resumes_after_the_last_commanded_sample(planner_restarted):
    bag, logs = planner_restarted
    for topic in ("/x/desired", "/x/command", "/x/measured"):
        assert bag.tracks[topic].missing.size == 0, topic
    assert bag.duplicates.get("/x/command", 0) == 0 and bag.duplicates.get("/x/measured", 0) == 0
    restarted = logs["x/planner"].split("restarted by run_loop", 1)[1]
    assert "resuming at sample" in restarted, restarted[:2000]
    # The database being filled when the planner died is whole: the simulated plant's time
    # advances only with its commands, so nothing happened to it in the outage, and run_loop
    # turns the compensator's wall-time silence rule off (on a real stage the input is held
    # and creep goes on; there the default discards it). Every database is there, numbered by
    # its first sample.
    resumed = int(restarted.split("resuming at sample ", 1)[1].split()[0])
    expected = list(range(0, N_SAMPLES, N_K))
    assert [first for _, first, _ in bag.databases] == expected, (resumed, bag.databases)


def test_planner_restart_stays_compensated(planner_restarted):
    bag, _ = planner_restarted
    report = report_from_bag(bag, "x", N_K, seed=0)
    factor = report.nrmse_uncompensated(3) / report.nrmse(3)
    print(f"NRMSE from database 3 with a planner restart: {report.nrmse(3):.5f} (factor {factor:.1f})")
    assert factor > 5.0                     # the bar of the uninterrupted loop (test_system_loop.py)
