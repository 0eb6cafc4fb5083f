# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Hypothesis-generated command chunks into the stage: nothing escapes, every reading is finite."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

from piezo_msgs.msg import SampleChunk  # noqa: E402
from piezo_sim.stage_node import StageNode  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


@pytest.fixture(scope="module")
def channel():
    # A short cap keeps the test fast; the capping itself is what is exercised.
    node = StageNode(parameter_overrides=[Parameter("axes", value=["x"]), Parameter("max_hold_simulated", value=200)])
    ch = node.channels["x"]
    ch.publisher = Capture()
    yield ch
    node.destroy_node()


small = st.integers(-50, 50)


@settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))
@given(step=st.one_of(*[small] * 9, st.sampled_from([60_001, 2**40])),   # 1 in 10: a long gap
       vals=st.lists(st.one_of(st.floats(-10, 10), st.floats(allow_nan=True, allow_infinity=True, width=64)),
                     max_size=30))
def test_command_chunks(channel, step, vals):
    """Every chunk gets its answer: a chunk that starts before the next sample is a repeat
    (nothing simulated, counted); any other is simulated after the gap held, one reading per
    command, finite and inside the converter's range.
    """
    core = channel.core
    expected = core.next_index
    msg = SampleChunk()
    msg.axis, msg.first_sample_index, msg.sample_time = "x", max(expected + step, 0), 1e-3
    msg.values = vals
    repeats, gaps = core.repeats, core.gaps
    channel.publisher.clear()
    channel.on_command(msg)
    if msg.first_sample_index < expected:
        assert not channel.publisher and core.repeats == repeats + 1 and core.next_index == expected
        return
    (out,) = channel.publisher
    y = np.asarray(out.values)
    assert out.first_sample_index == msg.first_sample_index and y.size == len(vals)
    assert np.all(np.isfinite(y)) and np.all(np.abs(y) <= 10.0)
    assert core.next_index == msg.first_sample_index + len(vals)
    assert core.gaps == gaps + (msg.first_sample_index > expected)
