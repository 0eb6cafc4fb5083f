# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Hypothesis-generated messages into the compensator's callbacks: nothing escapes, nothing invalid goes out."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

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


#: Where a chunk starts relative to the next sample expected: mostly near it (repeats, gaps),
#: now and then far beyond (a long outage).
offset = st.one_of(*[st.integers(-60, 60)] * 9, st.integers(0, 2**40))


@FUZZ
@given(step=offset, vals=values, final=st.booleans())
def test_desired_chunks(node, step, vals, final):
    """Every desired chunk is answered: one command chunk of the same samples, finite and
    within the amplifier's limits, or, starting before the next sample, a repeat (counted).
    """
    streams = node.streams
    expected = node.core.next_sample_index
    first = max(expected + step, 0)
    repeats = streams.repeated_chunks
    node.command_pub.clear()
    node.on_desired(chunk(first, vals, final))
    if first < expected:
        assert not node.command_pub and streams.repeated_chunks == repeats + 1
        return
    (out,) = node.command_pub
    x = np.asarray(out.values)
    assert out.first_sample_index == first and x.size == len(vals)
    assert np.all(np.isfinite(x)) and np.all(np.abs(x) <= 7.5)
    assert node.core.next_sample_index == first + len(vals)


@FUZZ
@given(step=offset, vals=values)
def test_measured_chunks(node, step, vals):
    """Every measured chunk is accounted for: paired with the commands of its samples and
    recorded (complete databases published, each of N_k finite samples), or not used, counted
    as unpaired or rejected.
    """
    streams = node.streams
    first = max(node.core.next_sample_index - 200 + step, 0)      # mostly among the samples commanded
    counts = (streams.history.unpaired, streams.rejected_measurements, streams.databases)
    node.database_pub.clear()
    node.on_measured(chunk(first, vals))
    unpaired, rejected, databases = (streams.history.unpaired - counts[0], streams.rejected_measurements - counts[1],
                                     streams.databases - counts[2])
    assert unpaired + rejected <= 1 and len(node.database_pub) == databases
    if unpaired or rejected:
        assert databases == 0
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
