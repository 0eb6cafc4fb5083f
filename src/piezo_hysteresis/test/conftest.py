# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Shared strategies: random valid MPI models and desired signals with reversals and dwells
(the helpers live in piezo_hysteresis.testing, for other packages' tests too).
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from piezo_hysteresis.testing import STRUCTURE, random_weights, segments_signal  # noqa: F401 (for the tests)

settings.register_profile("ci", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")

segment = st.tuples(st.floats(-3.5, 3.5, allow_nan=False).map(lambda v: round(v, 3)), st.integers(1, 300),
                    st.integers(0, 200))
signals = st.lists(segment, min_size=2, max_size=8).map(segments_signal)
seeds = st.integers(0, 2**32 - 1)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
