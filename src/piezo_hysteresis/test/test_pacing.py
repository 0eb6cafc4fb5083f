# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The planner's pacing: consecutive whole chunks by the clock, bounded by the consumer's progress."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from piezo_hysteresis.runtime.pacing import Pacer


@settings(max_examples=60, deadline=None)
@given(steps=st.lists(st.floats(0.0, 0.3), min_size=1, max_size=40),
       reports=st.lists(st.integers(0, 4000), min_size=1, max_size=40),
       lead=st.sampled_from([0, 10, 500, 2000]))
def test_chunks_are_consecutive_and_never_past_the_lead(steps, reports, lead):
    pacer = Pacer(1e-3, 5.0, 10, 4000, lead)
    now = 0.0
    pacer.start(now)
    expected = 0
    for dt, report in zip(steps, reports * len(steps)):
        now += dt
        pacer.consumer_at(report)
        for first, count, final in pacer.due(now):
            assert first == expected and (count == 10 or final)
            expected += count
            if lead:
                assert first + count <= pacer.consumer_next + lead
        assert pacer.next_index == expected <= 4000


def test_the_last_chunk_may_be_short_and_is_final():
    pacer = Pacer(1e-3, 1.0, 10, 25)
    pacer.start(0.0)
    assert pacer.due(1.0) == [(0, 10, False), (10, 10, False), (20, 5, True)] and pacer.done
    assert pacer.due(2.0) == []


def test_a_resumed_run_starts_at_its_sample_and_an_endless_one_never_ends():
    pacer = Pacer(1e-3, 1.0, 10, math.inf)
    pacer.start(5.0, first=250)
    assert pacer.due(5.02)[0][0] == 250 and not pacer.done


@pytest.mark.parametrize("args", [(0.0, 1.0, 10, 10), (1e-3, 0.0, 10, 10), (1e-3, 1.0, 0, 10),
                                  (1e-3, 1.0, 10, 10, -1), (1e-3, 1.0, 10, 10, 5)])
def test_impossible_pacing_is_refused(args):
    with pytest.raises(ValueError):
        Pacer(*args)


def test_an_inactive_consumer_holds_nothing_back():
    pacer = Pacer(1e-3, 1.0, 10, 10000, max_lead=100)
    pacer.start(0.0)
    pacer.consumer_at(0, active=False)
    assert pacer.due(1.0)[-1][0] == 990                 # a second of samples: not bound while inactive
    pacer.consumer_at(1000, active=True)
    assert pacer.due(2.0)[-1][0] + 10 == 1100           # active again: the bound holds
