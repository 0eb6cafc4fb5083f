# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.trajectory import PickAndPlace, TrajectoryStream

SET_B = PickAndPlace((-3.0, -1.0, 0.0, 1.0, 3.0), seed=4)


@settings(max_examples=50, deadline=None)
@given(sizes=st.lists(st.integers(0, 3000), min_size=1, max_size=40))
def test_chunks_of_any_size_join_into_the_generated_trajectory(sizes):
    stream = TrajectoryStream(SET_B)
    joined = np.concatenate([stream.chunk(stream.next_index, n) for n in sizes])
    np.testing.assert_array_equal(joined, SET_B.generate(sum(sizes)))


def test_a_resumed_stream_serves_the_samples_of_an_uninterrupted_one():
    stream = TrajectoryStream(SET_B)
    stream.skip_to(123_457)
    np.testing.assert_array_equal(stream.chunk(123_457, 500), SET_B.generate(123_957)[123_457:])
    with pytest.raises(ModelError, match="skip back"):
        stream.skip_to(10)


def test_quintic_moves_end_at_final_states_and_stay_within_them():
    y = PickAndPlace((-3.0, 0.0, 3.0), order="cyclic").generate(20_000)
    assert y.min() >= -3.0 and y.max() <= 3.0
    assert np.max(np.abs(np.diff(y))) < 0.05          # smooth: no jumps at 1 kHz
    assert set(np.round(y[np.diff(y, prepend=np.nan) == 0], 12)) <= {-3.0, 0.0, 3.0}


def test_stream_keeps_no_history():
    # An hour at 1 kHz in 1 s chunks: the stream holds at most the rest of one segment.
    stream = TrajectoryStream(SET_B)
    for _ in range(3600):
        stream.chunk(stream.next_index, 1000)
    longest_segment = int(round((1.2 + 1.0) / SET_B.sample_time))
    assert stream._pending.size <= longest_segment


@pytest.mark.parametrize("first, count", [(5, 10), (0, -1)])
def test_out_of_order_or_negative_chunks_are_refused(first, count):
    with pytest.raises(ModelError, match="consecutive"):
        TrajectoryStream(SET_B).chunk(first, count)
