# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Hypothesis-generated messages into the compensator's callbacks: nothing escapes, nothing invalid goes out."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros(65)

from rclpy.parameter import Parameter  # noqa: E402

from piezo_compensator.compensator_node import CompensatorNode  # noqa: E402
from piezo_hysteresis import MPIWeights  # noqa: E402
from piezo_hysteresis.identification.identifier import IdentificationResult  # noqa: E402
from piezo_hysteresis.identification.qp import Status  # noqa: E402
from piezo_hysteresis.runtime.parameters import MODEL, structure_from  # noqa: E402
from piezo_msgs.msg import SampleChunk, Weights  # noqa: E402
from piezo_ros.messages import result_to_weights_msg  # noqa: E402

FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
values = st.lists(st.one_of(anything, st.floats(-5, 5)), max_size=40)
index = st.one_of(st.integers(0, 5000), st.integers(0, 2**63))

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


@pytest.fixture(scope="module")
def node():
    n = CompensatorNode(parameter_overrides=[Parameter("database_size", value=50)])
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    yield n
    n.destroy_node()


def chunk(first, vals, final=False):
    msg = SampleChunk()
    msg.axis, msg.first_sample_index, msg.sample_time, msg.values, msg.final = "x", first, 1e-3, vals, final
    return msg


@FUZZ
@given(first=index, vals=values, final=st.booleans())
def test_desired_chunks(node, first, vals, final):
    node.command_pub.clear()
    node.on_desired(chunk(first, vals, final))
    for out in node.command_pub:
        x = np.asarray(out.values)
        assert x.size == len(vals) and np.all(np.isfinite(x)) and np.all(np.abs(x) <= 7.5)


@FUZZ
@given(first=index, vals=values)
def test_measured_chunks(node, first, vals):
    node.database_pub.clear()
    node.on_measured(chunk(first, vals))
    for db in node.database_pub:
        assert np.all(np.isfinite(db.x)) and np.all(np.isfinite(db.y)) and len(db.x) == len(db.y) == 50


STRUCTURE = structure_from({**{s.name: s.default for s in MODEL}, "sample_time": 1e-3})
NOMINAL = IdentificationResult(0, 1, Status.SOLVED, MPIWeights.nominal(STRUCTURE, 1.2), 0.0, 0.0, 1)
VALID = result_to_weights_msg(NOMINAL, STRUCTURE, Weights(), "x")
FIELDS = ["play_thresholds", "superposition_thresholds", "creep_thresholds", "creep_eigenvalues",
          "play_weights", "superposition_weights", "creep_weights"]


@FUZZ
@given(field=st.sampled_from(FIELDS), vals=st.lists(anything, max_size=15), status=st.integers(0, 255),
       sample_time=st.one_of(st.just(1e-3), anything))
def test_weights_messages(node, field, vals, status, sample_time):
    msg = Weights()
    for name in FIELDS:
        setattr(msg, name, list(getattr(VALID, name)))
    setattr(msg, field, vals)
    msg.status, msg.sample_time, msg.output_unit = status, sample_time, "V"
    node.on_weights(msg)
    # whatever was accepted is a valid model: the next commands stay finite and in range
    node.command_pub.clear()
    node.on_desired(chunk(node.core.next_sample_index, [0.0, 2.9, -2.9, 1e6]))
    assert all(np.all(np.isfinite(m.values)) and np.all(np.abs(np.asarray(m.values)) <= 7.5)
               for m in node.command_pub)
