# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The identifier killed (SIGKILL) mid-run and started again: the loop goes on (issue 7).

The compensator keeps its current weights while the identifier is down; the restarted
identifier rebuilds its window from the replayed database history (transient_local) and
publishes weights for the new databases; its republished weights of old databases are
ignored by the compensator. No sample is lost on any stream.
"""
import numpy as np
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag
from piezo_bringup.run_loop import Restart
from piezo_bringup.tracking_report import report_from_bag

DURATION = SETTINGS["duration"]
N_K = SETTINGS["database_size"]
# Database 8 decided: weights published, or the candidate held back by the validation gate.
KILL_AFTER = r"database 8: (weights published|candidate held back)"
DOWN_S = 3.0                          # wall seconds: about 6 databases at rate factor 2


@pytest.fixture(scope="module")
def restarted_run(tmp_path_factory):
    return run_loop_and_read_bag(tmp_path_factory.mktemp("restart"),
                                 restart=Restart("x/identifier", KILL_AFTER, DOWN_S))


def test_no_sample_is_lost_while_the_identifier_is_down(restarted_run):
    bag, _ = restarted_run
    for topic in ("/x/desired", "/x/command", "/x/measured"):
        assert bag.tracks[topic].missing.size == 0, topic
    assert [d[1] for d in bag.databases] == list(range(0, int(DURATION * 1000), N_K))


def test_weights_stop_while_down_and_resume_for_new_databases(restarted_run):
    bag, logs = restarted_run
    indices = [w.database_index for w in bag.weights]
    n_db = int(DURATION * 1000) // N_K
    assert "restarted by run_loop" in logs["x/identifier"]
    assert indices and max(indices) == n_db - 1, indices            # weights for the last database
    # While the identifier was down some databases got no weights, or the restarted one
    # republished old ones from the replayed history (the compensator ignores those).
    republished = [w for prev, w in zip(bag.weights, bag.weights[1:]) if w.database_index <= prev.database_index]
    assert republished or set(range(n_db)) - set(indices), indices
    # Solved weights of an old database are ignored as stale; a republished gated answer changes
    # nothing and is logged as gated (the compensator checks the gate first: seen in a CI run).
    if any(w.status == w.STATUS_SOLVED for w in republished):
        assert "ignored" in logs["x/compensator"]
    assert "rejected" not in logs["x/compensator"]


def test_tracking_stays_compensated_through_the_restart(restarted_run):
    bag, _ = restarted_run
    report = report_from_bag(bag, "x", N_K, seed=0)
    factor = report.nrmse_uncompensated(3) / report.nrmse(3)
    per_db = np.round(report.per_database(report.y), 4)
    print(f"NRMSE from database 3 with a restart: {report.nrmse(3):.5f} vs uncompensated "
          f"{report.nrmse_uncompensated(3):.5f} (factor {factor:.1f}); per database {per_db}")
    # The same bar as the uninterrupted loop (test_system_loop.py).
    assert factor > 5.0
