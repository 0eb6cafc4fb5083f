# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop over ROS on the unipolar stage (amplifier -1 ... 7.5 V, sensor in um with an
offset; piezo_ros/config/unipolar.yaml), judged from its bag.
"""
import numpy as np
import pytest
from loop_fixture import SETTINGS, run_loop_and_read_bag

from piezo_experiments.experiment import Config, run_config, trajectory
from piezo_bringup.tracking_report import report_from_bag
from piezo_hysteresis.runtime.weights_file import save_weights

N_K = SETTINGS["database_size"]


@pytest.fixture(scope="module")
def unipolar_bag(tmp_path_factory):
    bag, _ = run_loop_and_read_bag(tmp_path_factory.mktemp("unipolar"), stage="unipolar")
    return bag


def test_every_sample_and_a_weights_message_per_database(unipolar_bag):
    n = int(SETTINGS["duration"] * 1000)
    for topic in ("/x/desired", "/x/command", "/x/measured"):
        track = unipolar_bag.tracks[topic]
        assert track.values.shape[0] == n and track.missing.size == 0, topic
    y = unipolar_bag.tracks["/x/measured"].values
    assert y.min() > 50.0            # micrometres about the 120 um offset: 0 is outside the readings
    assert [w.database_index for w in unipolar_bag.weights] == list(range(n // N_K))
    w = unipolar_bag.weights[0]
    assert (w.output_unit, w.input_min, w.input_max, w.has_offset) == ("um", 1.55, 4.95, True)


def test_ros_tracks_as_the_offline_loop_of_the_same_stage(unipolar_bag):
    """The ROS run and the offline run of the same configuration are the same computation."""
    report = report_from_bag(unipolar_bag, "x", N_K, seed=0, stage="unipolar")
    y_d = trajectory("B", 0, SETTINGS["duration"], "unipolar")
    assert np.array_equal(report.y_desired, y_d)
    offline = run_config(Config(N_K, SETTINGS["window_size"], validation_gate=True), y_d, 0, stage="unipolar")
    factor = report.nrmse_uncompensated(3) / report.nrmse(3)
    print(f"unipolar over ROS: NRMSE from database 3 {report.nrmse(3):.6f} (offline {offline.nrmse(3):.6f}), "
          f"factor {factor:.1f}")
    assert report.nrmse(3) == pytest.approx(offline.nrmse(3), rel=0.05)
    assert factor > 5.0


def test_a_run_started_from_a_weights_file_is_compensated_from_database_0(tmp_path):
    """Weights identified offline on another seed's run, loaded by the compensator's
    initial_weights: the first database already tracks like a converged one.
    """
    donor = run_config(Config(N_K, 7), trajectory("B", 1, 20.0, "unipolar"), 1, stage="unipolar")
    path = save_weights(tmp_path / "weights.yaml", [r.weights for r in donor.results if r.ok][-1],
                        {"source": "offline unipolar run, seed 1"})
    bag, _ = run_loop_and_read_bag(tmp_path / "run", stage="unipolar", duration=6.0,
                                   initial_weights=str(path))
    report = report_from_bag(bag, "x", N_K, seed=0, stage="unipolar")
    compensated = report.per_database(report.y)
    uncompensated = report.per_database(report.y_uncompensated)
    print("per database, compensated vs uncompensated:", np.round(compensated, 5), np.round(uncompensated, 5))
    assert compensated[0] < 0.2 * uncompensated[0]
