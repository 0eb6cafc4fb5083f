# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Hypothesis-generated Database messages into the identifier: nothing escapes, only valid weights go out."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

from piezo_identifier.identifier_node import IdentifierNode  # noqa: E402
from piezo_msgs.msg import Database  # noqa: E402
from piezo_ros.messages import weights_from_msg  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


@pytest.fixture(scope="module")
def node():
    n = IdentifierNode(parameter_overrides=[Parameter("window_size", value=2)])
    n.weights_pub, n.diagnostics_pub = Capture(), Capture()
    yield n
    n.destroy_node()


samples = st.one_of(st.floats(-4, 4), st.floats(allow_nan=True, allow_infinity=True, width=64))


OUTCOMES = ("published", "gated", "failures", "rejected", "replayed")


# derandomize: the same examples every run, so the run time of make test does not depend on the draw
@settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(n=st.integers(0, 300), extra=st.integers(-2, 2), seed=st.integers(0, 2**32 - 1),
       spike=st.one_of(st.none(), samples), step=st.one_of(*[st.integers(1, 3)] * 8, st.integers(-3, 0)),
       first=st.integers(0, 2**63), sample_time=st.sampled_from([1e-3, 1e-3, 2e-3, float("nan")]))
def test_database_messages(node, n, extra, seed, spike, step, first, sample_time):
    """Every database gets exactly one answer: weights published (valid), a candidate held back
    by the gate (published as gated), a failed solve or a refusal (nothing published, the reason
    kept), or a replay of an index already used (nothing). The index moves on from the last one
    (``step`` <= 0: a replay), so no example is lost to an earlier large index.
    """
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(0, 0.2, n)).clip(-3, 3)
    y = 1.2 * x + 0.01 * rng.standard_normal(n)
    if spike is not None and n:
        y[rng.integers(n)] = spike
    streams = node.streams
    last = -1 if streams.last_database is None else streams.last_database
    index = max(last + step, 0)
    msg = Database()
    msg.axis, msg.database_index, msg.first_sample_index, msg.sample_time = "x", index, first, sample_time
    msg.x, msg.y = x.tolist(), y[:max(n + extra, 0)].tolist()
    before = {k: getattr(streams, k) for k in OUTCOMES}
    node.weights_pub.clear()
    node.on_database(msg)
    moved = [k for k in OUTCOMES if getattr(streams, k) != before[k]]
    assert len(moved) == 1 and getattr(streams, moved[0]) == before[moved[0]] + 1, moved
    outcome = moved[0]
    assert (outcome == "replayed") == (index <= last)
    if outcome in ("published", "gated"):
        (out,) = node.weights_pub
        assert out.database_index == index
        assert out.status == (out.STATUS_SOLVED if outcome == "published" else out.STATUS_GATED)
        if outcome == "published":
            assert not weights_from_msg(out).violations(1e-3)
    else:
        assert not node.weights_pub
        if outcome in ("failures", "rejected"):
            assert f"database {index}" in streams.last_problem
