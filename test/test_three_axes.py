# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Three axes at once: one stage, a planner, compensator and identifier per axis in its
namespace (/x, /y, /z), one recorder; the 3-D pick-and-place set xyz, 20 s at rate factor 2
in chunks of 50 samples. Eleven processes on two cores: with chunks of 10 the recorder fell
more than its 1 000-chunk history behind and 3 640-3 750 samples per axis were missing from
the bag (2026-12-16, make test); with 50 none (179 % CPU of the two cores, 33 s wall).

Every axis is judged from the bag alone, as the one-axis loop is (test_system_loop.py).
"""
import pytest

from loop_fixture import SETTINGS, run_loop_and_read_bag
from piezo_recordings.bag import read_loop_bag
from piezo_bringup.tracking_report import report_from_bag

AXES = ("x", "y", "z")
DURATION = 20.0
N_K = SETTINGS["database_size"]
MIN_FACTOR = 5.0          # as for one axis (test_system_loop.py)


@pytest.fixture(scope="module")
def three_axis_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("three-axes")
    _, logs = run_loop_and_read_bag(out, axes=AXES, trajectory_set="xyz", duration=DURATION,
                                   chunk_size=50)
    return {axis: read_loop_bag(out / "bag", axis) for axis in AXES}, logs


def test_every_node_of_every_axis_ran_in_its_namespace(three_axis_run):
    _, logs = three_axis_run
    for axis in AXES:
        for node in ("planner", "compensator", "identifier"):
            assert f"[{axis}.{node}]" in logs[f"{axis}/{node}"], f"{axis}/{node} not in /{axis}"


@pytest.mark.parametrize("axis", AXES)
def test_no_sample_is_missing_and_weights_follow_every_database(three_axis_run, axis):
    bags, _ = three_axis_run
    bag = bags[axis]
    n = int(DURATION * 1000)
    for topic in (f"/{axis}/desired", f"/{axis}/command", f"/{axis}/measured"):
        track = bag.tracks[topic]
        assert track.values.shape[0] == n and track.missing.size == 0, f"{topic}: missing {track.missing[:10]}"
        assert track.final_seen
    assert [d[1] for d in bag.databases] == list(range(0, n, N_K))
    assert [w.database_index for w in bag.weights] == [d[0] for d in bag.databases]


@pytest.mark.parametrize("axis", AXES)
def test_each_axis_tracks_well_below_uncompensated_from_database_3(three_axis_run, axis):
    bags, _ = three_axis_run
    report = report_from_bag(bags[axis], axis, N_K, seed=0)
    factor = report.nrmse_uncompensated(3) / report.nrmse(3)
    print(f"axis {axis}: NRMSE from database 3 {report.nrmse(3):.5f} vs uncompensated "
          f"{report.nrmse_uncompensated(3):.5f} ({factor:.1f} x)")
    assert factor > MIN_FACTOR
