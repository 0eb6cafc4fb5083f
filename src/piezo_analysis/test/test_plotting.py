# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The figures' min-max decimation keeps what a line plot shows."""
import numpy as np

from piezo_analysis.plotting import envelope


def test_envelope_keeps_each_bins_extremes_in_time_order():
    rng = np.random.default_rng(4)
    t = np.arange(100_003) * 1e-3
    v = np.cumsum(rng.normal(size=t.size))
    v[777] = 1e3                                   # a spike the figure must show
    te, ve = envelope(t, v, columns=500)
    width = -(-t.size // 500)
    bins = -(-t.size // width)
    assert te.size == 2 * bins <= 1000 and np.all(np.diff(te) >= 0)
    assert ve.max() == v.max() and ve.min() == v.min() and 1e3 in ve
    for b in (0, 123, bins - 1):                   # each bin's min and max, nothing else
        part = v[b * width:(b + 1) * width]
        assert part.size and sorted(ve[2 * b:2 * b + 2]) == [part.min(), part.max()]


def test_short_lines_are_left_alone():
    t = np.arange(50.0)
    te, ve = envelope(t, t ** 2, columns=20)
    assert te is t or np.array_equal(te, t)
    np.testing.assert_array_equal(ve, t ** 2)
