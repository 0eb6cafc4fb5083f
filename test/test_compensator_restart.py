"""The compensator killed (SIGKILL) mid-run and started again: the loop goes on.

While it is down the stage gets no commands and the planner goes on publishing. The new
compensator gets the desired history (transient_local, 10 s) and the latched weights,
commands the samples the stage has not had yet (when DDS hands it the history before live
chunks), and numbers its databases as its predecessor did (database i starts at sample
i N_k), so the identifier takes the new ones. Measurements that answer the predecessor's
commands (the stage's replayed history) go into no database.
"""
import numpy as np
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag
from piezo_analysis.run_loop import Restart
from piezo_analysis.tracking_report import report_from_bag
from piezo_hysteresis.metrics import nrmse

DURATION = SETTINGS["duration"]
N_K = SETTINGS["database_size"]
KILL_AFTER = "weights of database 8 (window 7) accepted"
DOWN_S = 3.0                          # wall seconds: about 6 s of samples at rate factor 2


@pytest.fixture(scope="module")
def restarted_run(tmp_path_factory):
    return run_loop_and_read_bag(tmp_path_factory.mktemp("compensator-restart"), domain_id=76,
                                 restart=Restart("compensator", KILL_AFTER, DOWN_S))


def test_only_samples_of_the_outage_can_go_uncommanded(restarted_run):
    bag, logs = restarted_run
    assert "restarted by run_loop" in logs["compensator"]
    assert bag.tracks["/x/desired"].missing.size == 0
    # Usually the new compensator gets the desired history first and commands the samples of
    # the outage late. DDS may hand it a live chunk before the history (seen in 1 of 4 runs):
    # then the samples of the outage have no command, the stage holds its input through them
    # and publishes no measurement for them. Either way that is one block, inside the outage.
    missing = bag.tracks["/x/command"].missing
    print(f"samples without a command: {missing.size}" + (f" ({missing[0]}..{missing[-1]})" if missing.size else ""))
    np.testing.assert_array_equal(bag.tracks["/x/measured"].missing, missing)
    if missing.size:
        assert np.all(np.diff(missing) == 1)
        assert missing[0] >= 9 * N_K                      # after the database whose weights were in effect
        assert missing.size <= DOWN_S * SETTINGS["rate_factor"] * 1000 * 2


def test_databases_keep_their_numbers_and_weights_resume(restarted_run):
    bag, logs = restarted_run
    n_db = int(DURATION * 1000) // N_K
    assert all(first == index * N_K and n == N_K for index, first, n in bag.databases), bag.databases
    published = {index for index, _, _ in bag.databases}
    # Every database after the one the kill interrupted (or after the uncommanded block).
    missing = bag.tracks["/x/command"].missing
    after = int(missing[-1]) // N_K + 1 if missing.size else 10
    assert after < n_db - 3 and set(range(after, n_db)) <= published, sorted(published)
    weights = [w.database_index for w in bag.weights]
    assert max(weights) == n_db - 1, weights                               # the identifier took them
    restarted_log = logs["compensator"].split("restarted by run_loop", 1)[1]
    assert "accepted" in restarted_log and "rejected" not in restarted_log


def test_tracking_stays_compensated_through_the_restart(restarted_run):
    bag, _ = restarted_run
    report = report_from_bag(bag, "x", N_K, seed=0)
    # From database 3 on, over the samples that were measured (see the test above).
    measured = np.isfinite(report.y) & (np.arange(report.y.size) >= 3 * N_K)
    compensated = nrmse(report.y_desired[measured], report.y[measured])
    uncompensated = nrmse(report.y_desired[measured], report.y_uncompensated[measured])
    error = (report.y - report.y_desired)[: report.y.size // N_K * N_K].reshape(-1, N_K)
    rmse_mv = 1e3 * np.sqrt(np.nanmean(error ** 2, axis=1))
    print(f"NRMSE from database 3 with a compensator restart: {compensated:.5f} vs uncompensated "
          f"{uncompensated:.5f} (factor {uncompensated / compensated:.1f}); RMSE per database [mV] "
          f"{np.round(rmse_mv, 1)}")
    if bag.tracks["/x/command"].missing.size == 0:
        # The new inverse warmed up through the replayed desired history: the same bar as the
        # uninterrupted loop (test_system_loop.py); measured 11.7-16.
        assert uncompensated / compensated > 5.0
    else:
        # No history: the new inverse starts from a relaxed state at the live sample and the
        # databases right after it track at 250-470 mV RMSE; measured 3.5 in one run.
        assert uncompensated / compensated > 2.0
