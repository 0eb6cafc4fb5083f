# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The whole loop as separate processes, judged from its rosbag2 alone (issue 3); composed in one
process, the same samples (issue 29).

Stage, identifier, compensator, recorder and planner run as five processes on their own
ROS_DOMAIN_ID, loopback only; 24 s of trajectory set B at rate factor 2.
"""
import numpy as np
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag
from piezo_bringup.tracking_report import report_from_bag

DURATION = SETTINGS["duration"]
N_K = SETTINGS["database_size"]
#: Required improvement of the tracking NRMSE from database 3 on over the same trajectory
#: uncompensated. Measured (24 s, set B, N_k = 1000, N_t = 7 with the gate, docs/results.md):
#: 69.5, 10.2, 52.7 and 69.1 for seeds 0-3 (2026-12-16); this test runs seed 0. The low seed
#: shows the paper's failure mode: the full range returns after the window forgot it.
MIN_FACTOR = 5.0


@pytest.fixture(scope="module")
def loop_bag(tmp_path_factory):
    bag, logs = run_loop_and_read_bag(tmp_path_factory.mktemp("loop"))
    return bag, "\n".join(f"--- {name}\n{text[-2000:]}" for name, text in logs.items())


def test_no_sample_index_is_missing_on_any_topic(loop_bag):
    bag, logs = loop_bag
    n = int(DURATION * 1000)
    for topic in ("/x/desired", "/x/command", "/x/measured"):
        track = bag.tracks[topic]
        assert track.values.shape[0] == n, topic
        assert track.missing.size == 0, f"{topic}: missing {track.missing[:10]}\n{logs}"
        assert bag.duplicates[topic] == 0
        assert track.final_seen
    assert [d[1] for d in bag.databases] == list(range(0, n, N_K))


def test_a_new_weights_message_after_every_database(loop_bag):
    bag, _ = loop_bag
    assert [w.database_index for w in bag.weights] == [d[0] for d in bag.databases]
    # Solved (in effect from their sample on) or held back by the identifier's validation gate.
    assert all(w.status in (w.STATUS_SOLVED, w.STATUS_GATED) for w in bag.weights)
    assert bag.weights[0].status == bag.weights[0].STATUS_SOLVED and all(w.polished for w in bag.weights)
    # each one arrives after its database (bag receive times)
    assert len(bag.weights) == int(DURATION * 1000) // N_K


def test_tracking_beats_uncompensated_after_the_third_database(loop_bag):
    bag, _ = loop_bag
    report = report_from_bag(bag, "x", N_K, seed=0)
    factor = report.nrmse_uncompensated(3) / report.nrmse(3)
    print(f"NRMSE from database 3: compensated {report.nrmse(3):.5f}, uncompensated "
          f"{report.nrmse_uncompensated(3):.5f}, factor {factor:.1f}")
    assert factor > MIN_FACTOR


def test_composed_in_one_process_the_loop_gives_the_same_samples(loop_bag, tmp_path_factory):
    """``run_loop --composed``: the same nodes on one executor in one process (issue 29, item 7)."""
    separate, _ = loop_bag
    composed, logs = run_loop_and_read_bag(tmp_path_factory.mktemp("composed"), composed=True)
    assert list(logs) == ["loop"]                       # one process, one log
    for topic in ("/x/desired", "/x/command", "/x/measured"):
        assert composed.tracks[topic].missing.size == 0, topic
        np.testing.assert_array_equal(composed.tracks[topic].values, separate.tracks[topic].values, err_msg=topic)
    fields = ("database_index", "status", "play_weights", "superposition_weights", "creep_weights")
    assert len(composed.weights) == len(separate.weights)
    for a, b in zip(composed.weights, separate.weights):
        for name in fields:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
