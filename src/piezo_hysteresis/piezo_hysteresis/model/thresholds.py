# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Threshold and eigenvalue construction (ERRATA "Usual threshold choices", Sec. 2.3).

The paper places the thresholds on a range symmetric about 0. Here they are placed on the
operating range itself: play thresholds from the input half-span, superposition
thresholds from the output half-span, both about the range's midpoint (the operators act
on ``x - x_c`` and ``y - y_c``, :class:`~piezo_hysteresis.model.structure.ModelStructure`). For a
range symmetric about 0 this is the paper's choice.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_scalar
from piezo_hysteresis.model.structure import ModelStructure


def play_thresholds(n: int, half_span: float) -> np.ndarray:
    """``r_Hi = i / (n+1) * h_x`` for i = 0..n; shape (n+1,).

    ``h_x`` is the input half-span (x_max - x_min) / 2, which is max|x| for the paper's
    symmetric drive. Every operator then moves under a drive over the whole range, whether
    the range is bipolar or unipolar.
    """
    if n < 0:
        raise ModelError(f"number of play operators beyond r_H0 must be >= 0, got {n}")
    h = finite_scalar(half_span, "input half-span")
    if h <= 0:
        raise ModelError(f"input half-span must be > 0, got {h!r}")
    return np.arange(n + 1) / (n + 1) * h


def superposition_thresholds(l: int, y_min: float, y_max: float) -> np.ndarray:  # noqa: E741 (the paper's l)
    """Thresholds ``r'_Sk`` of the inverse superposition on v = y - y_c, k = -l..l; shape (2l+1,).

    ``k / (l+1) * h_y`` with ``h_y = (y_max - y_min) / 2`` and ``y_c`` the midpoint: the
    paper's ``k / (l+1) * max(y)`` (k > 0) and ``|k| / (l+1) * min(y)`` (k < 0) applied to
    the centred output. The range need not contain 0 (a sensor with an offset).
    """
    lo, hi = finite_scalar(y_min, "y_min"), finite_scalar(y_max, "y_max")
    if not lo < hi:
        raise ModelError(f"superposition thresholds need y_min < y_max, got {lo!r}, {hi!r}")
    half = 0.5 * (hi - lo)
    k = np.arange(1, l + 1) / (l + 1) * half
    return np.concatenate([-k[::-1], [0.0], k])


def creep_eigenvalues(m: int, sample_time: float, first_decade: int = 0) -> np.ndarray:
    """``a_Kj = 1 / (10^(j-1) T_s)`` for j = 1..m, shape (m,), Sec. 2.3; ``first_decade`` > 0
    starts at the time constant 10^first_decade T_s instead of T_s.
    """
    if m < 1:
        raise ModelError(f"need at least one creep eigenvalue, got {m}")
    return 1.0 / (10.0 ** np.arange(first_decade, first_decade + m) * sample_time)


def range_structure(input_range: tuple[float, float], output_range: tuple[float, float], sample_time: float, *,
                    n_play: int = 11, n_superposition: int = 11, n_creep: int = 11, n_eigenvalues: int = 6,
                    output_unit: str = "V", offset: bool = False, creep_first_decade: int = 0) -> ModelStructure:
    """The paper-sized structure on an operating range (11 play, 11 inverse-superposition,
    creep on the play thresholds).

    Parameters
    ----------
    input_range : (float, float)
        [x_min, x_max] of the drive [V], any sign (a unipolar amplifier: e.g. (0, 10)).
    output_range : (float, float)
        [y_min, y_max] the output reaches [output unit], any offset.
    sample_time : float
        T_s [s].
    n_creep : int
        Creep operators on the first ``n_creep`` play thresholds.
    offset : bool
        Identify an offset weight w_0 too (any recording whose output offset is unknown).
    creep_first_decade : int
        Creep time constants from 10^creep_first_decade T_s on (0: the paper's T_s).
    """
    from piezo_hysteresis.model.structure import _range
    x_lo, x_hi = _range(input_range, "input range")
    y_lo, y_hi = _range(output_range, "output range")
    r_h = play_thresholds(n_play - 1, 0.5 * (x_hi - x_lo))
    if not 0 <= n_creep <= n_play:
        raise ModelError(f"n_creep must be within 0..{n_play}, got {n_creep}")
    if n_superposition % 2 != 1:
        raise ModelError(f"n_superposition must be odd, got {n_superposition}")
    return ModelStructure(
        play_thresholds=r_h,
        superposition_thresholds=superposition_thresholds(n_superposition // 2, y_lo, y_hi),
        creep_thresholds=r_h[:n_creep],
        creep_eigenvalues=(creep_eigenvalues(n_eigenvalues, sample_time, creep_first_decade) if n_creep
                           else np.empty(0)),
        sample_time=sample_time,
        output_unit=output_unit,
        input_range=(x_lo, x_hi),
        output_range=(y_lo, y_hi),
        offset=offset,
    )


def paper_structure(max_abs_input: float, y_min: float, y_max: float, sample_time: float, **kwargs) -> ModelStructure:
    """The paper's symmetric case of :func:`range_structure`: input range ``+-max|x|``.

    With ``y_min = -y_max`` the thresholds are the paper's; keyword arguments as there.
    """
    x_max = finite_scalar(max_abs_input, "max |x|")
    if x_max <= 0:
        raise ModelError(f"max |x| must be > 0, got {x_max!r}")
    return range_structure((-x_max, x_max), (y_min, y_max), sample_time, **kwargs)
