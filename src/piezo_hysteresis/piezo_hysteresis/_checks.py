# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Input checks at the library boundary: clear errors instead of silent wrong numbers."""
from __future__ import annotations

import numpy as np


class ModelError(ValueError):
    """Raised for invalid model structure, weights or signals."""


def finite_vector(values, name: str, *, length: int | None = None, min_length: int = 0) -> np.ndarray:
    """Return ``values`` as a finite 1-D float64 array, or raise :class:`ModelError`."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 1:
        raise ModelError(f"{name} must be 1-D, got shape {arr.shape}")
    if length is not None and arr.shape[0] != length:
        raise ModelError(f"{name} must have {length} values, got {arr.shape[0]}")
    if arr.shape[0] < min_length:
        raise ModelError(f"{name} needs at least {min_length} values, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ModelError(f"{name} has a non-finite value at index {bad} ({arr[bad]!r})")
    return arr


def finite_scalar(value, name: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(out):
        raise ModelError(f"{name} must be finite, got {out!r}")
    return out


def strictly_increasing(arr: np.ndarray, name: str) -> None:
    if arr.size > 1 and not np.all(np.diff(arr) > 0):
        i = int(np.flatnonzero(np.diff(arr) <= 0)[0])
        raise ModelError(f"{name} must be strictly increasing; {arr[i]!r} at index {i} is followed by {arr[i + 1]!r}")
