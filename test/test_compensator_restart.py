# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator killed (SIGKILL) mid-run and started again: the loop goes on.

While it is down the stage gets no commands and holds its input, and the planner goes on
publishing. The new compensator resumes from its predecessor's handover record (operator
state, held input, weights in effect; `handover_file`), does not command the desired
samples whose time passed while it was down (the planner's history, published before it
started), and continues at the live sample with the state advanced through the hold. This
does not depend on DDS handing it the planner's history, which Fast DDS does in some runs
and not in others. It numbers its databases as its predecessor did (database i starts at
sample i N_k), and each carries the operator state before its first sample, so the
identifier starts the first database after the gap from the stage's hysteresis state.
"""
import re

import numpy as np
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag
from piezo_bringup.run_loop import Restart
from piezo_bringup.tracking_report import report_from_bag
from piezo_hysteresis.metrics import nrmse

DURATION = SETTINGS["duration"]
N_K = SETTINGS["database_size"]
# Database 8's weights arrived, whether taken or held back by the identifier's validation gate.
KILL_AFTER = r"weights of database 6 (\(window|held back)"
DOWN_S = 1.0                          # wall seconds, plus the new process' start-up
START_UP_S = 10.0                     # allowance for that start-up on a slow, loaded machine
SLEW_STEP = 1.0                       # compensator.yaml: 1000 V/s at T_s = 1 ms
SETTLE = 10                           # samples after the outage left out of the tracking figure


@pytest.fixture(scope="module")
def restarted_run(tmp_path_factory):
    return run_loop_and_read_bag(tmp_path_factory.mktemp("compensator-restart"),
                                 restart=Restart("x/compensator", KILL_AFTER, DOWN_S))


def resumed_at(logs) -> int:
    """Sample index the new compensator took over at (from its log)."""
    restarted_log = logs["x/compensator"].split("restarted by run_loop", 1)[1]
    found = re.search(r"resuming from .* commanded samples up to (\d+)", restarted_log)
    assert found, restarted_log[:2000]
    return int(found.group(1)) + 1


def after_restart(logs) -> str:
    """What the successor compensator and the identifier logged after the restart (for a failure)."""
    restarted = logs["x/compensator"].split("restarted by run_loop", 1)[-1]
    identifier = [line for line in logs["x/identifier"].splitlines() if re.search(r"database (\d{2,})", line)]
    return "compensator after the restart:\n" + restarted[-6000:] + "\nidentifier:\n" + "\n".join(identifier[-30:])


def test_the_stage_holds_its_input_through_the_outage_only(restarted_run):
    bag, logs = restarted_run
    resumed = resumed_at(logs)
    assert bag.tracks["/x/desired"].missing.size == 0
    missing = bag.tracks["/x/command"].missing
    print(f"resumed at sample {resumed}; samples without a command: {missing.size}"
          + (f" ({missing[0]}..{missing[-1]})" if missing.size else ""))
    # One block from where the predecessor stopped to the live sample the successor started
    # at; the stage held its input through it and measured nothing (no sample was replayed).
    assert missing.size and np.all(np.diff(missing) == 1)
    assert missing[0] == resumed >= 7 * N_K
    assert missing.size <= (DOWN_S + START_UP_S) * SETTINGS["rate_factor"] * 1000
    np.testing.assert_array_equal(bag.tracks["/x/measured"].missing, missing)
    # The first new command is within one slew step of the input the amplifier held.
    x = bag.tracks["/x/command"].values
    held, first_new = x[missing[0] - 1], x[missing[-1] + 1]
    assert abs(first_new - held) <= SLEW_STEP + 1e-9, (held, first_new)


def test_databases_keep_their_numbers_and_weights_resume(restarted_run):
    bag, logs = restarted_run
    n_db = int(DURATION * 1000) // N_K
    assert all(first == index * N_K and n == N_K for index, first, n in bag.databases), bag.databases
    published = {index for index, _, _ in bag.databases}
    # Every database after the uncommanded block.
    missing = bag.tracks["/x/command"].missing
    after = int(missing[-1]) // N_K + 1
    assert after < n_db - 3 and set(range(after, n_db)) <= published, sorted(published)
    # The identifier started the first one after the gap from the state the database carried.
    assert "state from the database's" in logs["x/identifier"] and "relaxed at x[0]" not in logs["x/identifier"]
    weights = [w.database_index for w in bag.weights]
    assert max(weights) == n_db - 1, weights                               # the identifier took them
    restarted_log = logs["x/compensator"].split("restarted by run_loop", 1)[1]
    # It took (or the gate held back) new weights, and rejected none.
    assert re.search(r"accepted|held back", restarted_log) and "rejected" not in restarted_log


def test_tracking_stays_compensated_through_the_restart(restarted_run):
    bag, logs = restarted_run
    report = report_from_bag(bag, "x", N_K, seed=0)
    # From database 3 on, over the samples that were measured (see the first test), without
    # the step from the held input to the live desired sample: y_d moved on during the
    # outage, so the first new command jumps (slew-limited) and the stage's first
    # measurement after it is off by up to a volt (measured 0.34-0.86 V, one sample); no
    # compensator can avoid that.
    resumed = int(bag.tracks["/x/command"].missing[-1]) + 1
    index = np.arange(report.y.size)
    step = (index >= resumed) & (index < resumed + SETTLE)
    measured = np.isfinite(report.y) & (index >= 3 * N_K) & ~step
    print(f"error over the {SETTLE} samples after the outage [mV]: "
          f"{np.round(1e3 * (report.y - report.y_desired)[step], 1)}")
    compensated = nrmse(report.y_desired[measured], report.y[measured])
    uncompensated = nrmse(report.y_desired[measured], report.y_uncompensated[measured])
    error = (report.y - report.y_desired)[: report.y.size // N_K * N_K].reshape(-1, N_K)
    counts = np.isfinite(error).sum(axis=1)
    sums = np.where(np.isfinite(error), error ** 2, 0.0).sum(axis=1)
    rmse_mv = 1e3 * np.sqrt(np.divide(sums, counts, out=np.full(sums.shape, np.nan), where=counts > 0))
    print(f"NRMSE from database 3 with a compensator restart: {compensated:.5f} vs uncompensated "
          f"{uncompensated:.5f} (factor {uncompensated / compensated:.1f}); RMSE per database [mV] "
          f"{np.round(rmse_mv, 1)}")
    # Measured 52-119 in 9 runs, 7 of them 109-119 (uninterrupted run: 107); 19-117 with the step;
    # with a relaxed restart instead of the handover it was 1.8-16.
    assert uncompensated / compensated > 20.0, after_restart(logs)
    # And the step itself settles: once the slew-limited ramp from the held input has reached
    # the live desired value (one SLEW_STEP per sample; a 5.2 V step took 6 samples in one
    # run), the samples are tracked again.
    x = bag.tracks["/x/command"].values
    held = x[bag.tracks["/x/command"].missing[0] - 1]                 # the input the amplifier held
    ramp = int(np.ceil(abs(x[resumed + SETTLE] - held) / SLEW_STEP)) + 2
    settled = slice(resumed + ramp, resumed + ramp + SETTLE)
    assert np.nanmax(np.abs(report.y - report.y_desired)[settled]) < 0.05, ramp
