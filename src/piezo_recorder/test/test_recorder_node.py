# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The recorder node in process: its parameters, its diagnostics, and the bag it leaves (no spinning)."""
import pytest

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

from piezo_hysteresis import ModelError  # noqa: E402
from piezo_recorder.recorder_node import RecorderNode  # noqa: E402
from piezo_recordings.bag import bag_paths  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


def make(tmp_path, **overrides):
    values = {"output": str(tmp_path / "bag"), "topics": ["rec_node/a:piezo_msgs/msg/SampleChunk"], **overrides}
    return RecorderNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


def test_recorder_reports_counts_and_rates_on_diagnostics(tmp_path):
    rec = make(tmp_path)
    try:
        rec.diagnostics_pub = Capture()
        rec.counts["/rec_node/a"] = 42
        rec.publish_diagnostics()
        status = rec.diagnostics_pub[-1].status[0]
        values = {kv.key: kv.value for kv in status.values}
        assert status.name == "piezo_recorder: recorder" and values["messages"] == "42"
        assert values["/rec_node/a rate [1/s]"] == "42"
    finally:
        rec.destroy_node()


def test_destroying_the_node_closes_a_readable_bag(tmp_path):
    rec = make(tmp_path)
    rec.destroy_node()
    assert bag_paths(tmp_path / "bag") == [tmp_path / "bag"]           # metadata.yaml written
    assert (tmp_path / "bag" / "metadata.yaml").read_text().count("rec_node/a") >= 1


@pytest.mark.parametrize("overrides, message", [
    ({"topics": ["rec_node/a"]}, "must be 'topic:package/msg/Type"),
    ({"topics": ["rec_node/a:piezo_msgs/msg/SampleChunk:durable"]}, "must be 'topic:package/msg/Type"),
    ({"stop_on_final": ["rec_node/b"]}, "stop_on_final names topics that are not recorded"),
    ({"output": ""}, "parameter output"),
])
def test_bad_parameters_are_refused_before_any_bag_is_made(tmp_path, overrides, message):
    with pytest.raises(ModelError, match=message):
        make(tmp_path, **overrides)
    assert not (tmp_path / "bag").exists()


def test_an_existing_bag_is_not_overwritten(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "keep").write_text("mine")
    with pytest.raises(ModelError, match="exists already"):
        make(tmp_path)
    assert (tmp_path / "bag" / "keep").read_text() == "mine"
