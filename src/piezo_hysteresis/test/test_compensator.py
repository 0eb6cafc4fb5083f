# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest
from conftest import STRUCTURE, random_weights

from piezo_hysteresis import ModelError, MPIWeights
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator


def make(n_k=100, limits=(-5.0, 5.0)):
    return FeedforwardCompensator(STRUCTURE, 2.0, limits, n_k)


def test_nominal_gain_until_weights_then_the_inverse_model(rng):
    comp = make()
    np.testing.assert_allclose(comp.command(np.array([1.0, 2.0])), [0.5, 1.0])
    w = random_weights(rng)
    assert comp.offer_weights(w) is None and comp.compensating
    assert comp.command(np.array([2.0]))[0] != pytest.approx(1.0)


def test_queued_weights_take_effect_exactly_at_their_sample(rng):
    w = random_weights(rng)
    y_d = np.linspace(0, 2, 300)
    a = make()
    a.command(y_d[:150])
    assert a.offer_weights(w, apply_at=200) is None
    x_a = np.concatenate([a.command(y_d[150:170]), a.command(y_d[170:300])])   # chunking is irrelevant
    b = make()
    b.command(y_d[:150])
    xb1 = b.command(y_d[150:200])
    b.offer_weights(w)
    x_b = np.concatenate([xb1, b.command(y_d[200:300])])
    np.testing.assert_array_equal(x_a, x_b)
    assert a.late_weights == 0 and a.weights_swaps == 1


def test_late_weights_apply_at_once_and_are_counted(rng):
    comp = make()
    comp.command(np.zeros(50))
    comp.offer_weights(random_weights(rng), apply_at=10)
    assert comp.late_weights == 1 and comp.compensating


def test_refused_weights_keep_the_old_ones(rng):
    comp = make()
    bad = random_weights(rng)
    bad = MPIWeights(STRUCTURE, bad.play, -bad.superposition, bad.creep)
    assert "constraints" in comp.offer_weights(bad)
    assert not comp.compensating
    assert comp.command(np.array([1.0]))[0] == pytest.approx(0.5)


def test_databases_tile_the_samples_and_never_span_a_gap():
    comp = make(n_k=100)
    done = []
    for first in range(0, 250, 25):
        done += comp.record(first, np.full(25, first, float), np.zeros(25))
    assert [(d.index, d.first_sample_index) for d in done] == [(0, 0), (1, 100)]
    assert comp.database_end(1) == 200
    assert comp.record(225, np.zeros(25), np.zeros(25)) == []   # replayed chunk: ignored
    assert comp.repeated_samples == 25
    done = comp.record(300, np.zeros(100), np.zeros(100))      # 250..299 lost: partial database dropped
    assert [(d.index, d.first_sample_index) for d in done] == [(3, 300)]   # index = first sample / N_k


def test_databases_start_at_multiples_of_n_k_after_a_late_start_a_gap_or_a_discard():
    # A compensator started mid-stream (e.g. restarted) numbers databases as its predecessor.
    comp = make(n_k=100)
    done = comp.record(150, np.zeros(150), np.zeros(150))    # 150..199 wait for the boundary
    assert [(d.index, d.first_sample_index) for d in done] == [(2, 200)] and comp.unaligned_samples == 50
    assert comp.database_end(2) == 300 and comp.database_end(-1) is None
    comp.record(310, np.zeros(40), np.zeros(40))              # gap 300..309: 310..349 unaligned
    assert comp.unaligned_samples == 90
    done = comp.record(350, np.zeros(150), np.zeros(150))     # 350..399 wait, 400..499 fill
    assert [(d.index, d.first_sample_index) for d in done] == [(4, 400)] and comp.unaligned_samples == 140
    comp.record(500, np.zeros(30), np.zeros(30))
    assert comp.discard_partial_database() == 30             # e.g. a sensor silence
    done = comp.record(530, np.zeros(170), np.zeros(170))     # consecutive, but 530..599 wait
    assert [(d.index, d.first_sample_index) for d in done] == [(6, 600)] and comp.unaligned_samples == 210


def test_non_finite_desired_is_held_and_limits_hold():
    comp = make(limits=(-1.0, 1.0))
    x = comp.command(np.array([1.0, np.nan, 9.0, -np.inf, -9.0]))
    np.testing.assert_array_equal(x, [0.5, 0.5, 1.0, 1.0, -1.0])
    assert comp.held_samples == 2 and comp.clipped_samples == 2


def test_bad_construction_and_records():
    with pytest.raises(ModelError, match="below the"):
        make(n_k=3)
    with pytest.raises(ModelError, match="non-finite"):
        make().record(0, np.array([np.nan]), np.array([0.0]))


from conftest import seeds, signals  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(seed=seeds, y_d=signals, scale=st.floats(0.1, 20.0), lo=st.floats(-8, -0.1), hi=st.floats(0.1, 8),
       slew=st.floats(1.0, 5000.0), spikes=st.lists(st.integers(0, 10_000), max_size=5))
def test_commands_never_leave_the_range_nor_exceed_the_slew_rate(seed, y_d, scale, lo, hi, slew, spikes):
    """Random valid weights, random desired signals (scaled far beyond reach, with NaN and
    infinite spikes): every command is inside [x_min, x_max] and moves at most slew * T_s.
    """
    y_d = y_d * scale
    for i in spikes:
        if i < y_d.size:
            y_d[i] = [np.nan, np.inf, -np.inf, 1e9][i % 4]
    comp = FeedforwardCompensator(STRUCTURE, 2.0, (lo, hi), 100, slew_rate=slew)
    comp.offer_weights(random_weights(np.random.default_rng(seed)))
    x = np.concatenate([comp.command(y_d[k:k + 10]) for k in range(0, y_d.size, 10)])
    step = slew * STRUCTURE.sample_time
    assert np.all(np.isfinite(x))
    assert x.min() >= lo and x.max() <= hi
    assert np.all(np.abs(np.diff(np.concatenate([[min(max(0.0, lo), hi)], x]))) <= step * (1 + 1e-12) + 1e-15)


def test_databases_carry_the_operator_state_before_their_first_sample(rng):
    """The state the identifier needs to start a database after a gap: the regressor's over
    every command from the start.
    """
    from piezo_hysteresis.identification.regressor import regressor
    comp = make(n_k=100)
    comp.offer_weights(random_weights(rng))
    y_d = np.sin(np.linspace(0, 12, 450)) * 3
    x = np.concatenate([comp.command(y_d[i:i + 7]) for i in range(0, 450, 7)])
    databases = comp.record(0, x, np.zeros_like(x))
    assert [d.index for d in databases] == [0, 1, 2, 3]
    for d in databases:
        _, expected = regressor(STRUCTURE, x[:d.first_sample_index], np.zeros(d.first_sample_index))
        np.testing.assert_allclose(d.initial_state.play, expected.play, atol=1e-12)
        np.testing.assert_allclose(d.initial_state.creep, expected.creep, atol=1e-12)


def test_skipped_samples_advance_the_state_as_the_held_input(rng):
    """skip_to is the amplifier holding its last input: the creep goes on settling."""
    held, skipped = make(), make()
    for comp in (held, skipped):
        comp.offer_weights(random_weights(rng=np.random.default_rng(3)))
        comp.command(np.full(200, 3.0))
    for _ in range(500):
        held.inverse.hold()
    assert skipped.skip_to(700) == 500 and skipped.next_sample_index == 700
    np.testing.assert_allclose(skipped.operator_state.creep, held.operator_state.creep, rtol=0, atol=1e-12)
    np.testing.assert_allclose(skipped.command(np.array([2.0])), held.command(np.array([2.0])), atol=1e-12)
