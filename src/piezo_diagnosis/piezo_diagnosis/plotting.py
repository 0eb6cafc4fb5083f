# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Helpers for figures of long recordings."""
from __future__ import annotations

import numpy as np

#: Index bins per line: about twice the pixel columns of an 11-inch figure at 110 dpi.
COLUMNS = 2500


def envelope(t: np.ndarray, v: np.ndarray, columns: int = COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """The samples a line plot of (t, v) shows at screen resolution: the minimum and the
    maximum of each of ``columns`` bins of consecutive samples, in their time order.

    A line through them covers the same pixels as one through all N samples (min-max
    decimation), and matplotlib draws 2 * columns points instead of N: for 60 000 samples
    the diagnosis figures took a second. Lines of at most 4 * columns samples are returned
    unchanged; NaNs stay (they are the extreme of their bin and break the line there).

    Parameters
    ----------
    t, v : ndarray, shape (N,)

    Returns
    -------
    t, v : ndarray, shape (M,), M = N or at most 2 * columns
    """
    t, v = np.asarray(t), np.asarray(v)
    n = v.shape[0]
    if n <= 4 * columns:
        return t, v
    width = -(-n // columns)
    bins = -(-n // width)                   # <= columns; only the last bin is partly padded
    rows = np.pad(v, (0, bins * width - n), mode="edge").reshape(bins, width)
    base = np.arange(bins) * width
    pair = np.sort(np.stack([base + np.argmin(rows, axis=1), base + np.argmax(rows, axis=1)], axis=1), axis=1)
    keep = np.minimum(pair.ravel(), n - 1)
    return t[keep], v[keep]
