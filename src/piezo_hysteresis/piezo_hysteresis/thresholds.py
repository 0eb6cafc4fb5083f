"""Threshold and eigenvalue construction (ERRATA "Usual threshold choices", Sec. 2.3)."""
from __future__ import annotations

import numpy as np

from ._checks import ModelError, finite_scalar
from .structure import ModelStructure


def play_thresholds(n: int, max_abs_input: float) -> np.ndarray:
    """``r_Hi = i / (n+1) * max|x|`` for i = 0..n; shape (n+1,)."""
    if n < 0:
        raise ModelError(f"number of play operators beyond r_H0 must be >= 0, got {n}")
    x_max = finite_scalar(max_abs_input, "max |x|")
    if x_max <= 0:
        raise ModelError(f"max |x| must be > 0, got {x_max!r}")
    return np.arange(n + 1) / (n + 1) * x_max


def superposition_thresholds(l: int, y_min: float, y_max: float) -> np.ndarray:
    """Output-domain thresholds ``r'_Sk`` for k = -l..l, shape (2l+1,).

    ``k / (l+1) * max(y)`` for k > 0 and ``|k| / (l+1) * min(y)`` for k < 0, with
    ``min(y) < 0 < max(y)``.
    """
    lo, hi = finite_scalar(y_min, "min y"), finite_scalar(y_max, "max y")
    if not lo < 0 < hi:
        raise ModelError(f"superposition thresholds need min(y) < 0 < max(y), got {lo!r}, {hi!r}")
    k = np.arange(1, l + 1) / (l + 1)
    return np.concatenate([lo * k[::-1], [0.0], hi * k])


def creep_eigenvalues(m: int, sample_time: float) -> np.ndarray:
    """``a_Kj = 1 / (10^(j-1) T_s)`` for j = 1..m, shape (m,), Sec. 2.3."""
    if m < 1:
        raise ModelError(f"need at least one creep eigenvalue, got {m}")
    return 1.0 / (10.0 ** np.arange(m) * sample_time)


def paper_structure(max_abs_input: float, y_min: float, y_max: float, sample_time: float, *,
                    n_play: int = 11, n_superposition: int = 11, n_creep: int = 11, n_eigenvalues: int = 6,
                    output_unit: str = "V") -> ModelStructure:
    """The paper-sized structure: 11 play, 11 inverse-superposition, creep on the play thresholds.

    Creep thresholds are the first ``n_creep`` play thresholds.
    """
    r_h = play_thresholds(n_play - 1, max_abs_input)
    if not 0 <= n_creep <= n_play:
        raise ModelError(f"n_creep must be within 0..{n_play}, got {n_creep}")
    if n_superposition % 2 != 1:
        raise ModelError(f"n_superposition must be odd, got {n_superposition}")
    return ModelStructure(
        play_thresholds=r_h,
        superposition_thresholds=superposition_thresholds(n_superposition // 2, y_min, y_max),
        creep_thresholds=r_h[:n_creep],
        creep_eigenvalues=creep_eigenvalues(n_eigenvalues, sample_time) if n_creep else np.empty(0),
        sample_time=sample_time,
        output_unit=output_unit,
    )
