# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The model structure: everything about an MPI model except its weights."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_scalar, finite_vector, strictly_increasing
from piezo_hysteresis.model.operators import creep_gains


def _range(value, name: str) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be two numbers (min, max), got {value!r}") from None
    lo, hi = finite_scalar(lo, f"{name} min"), finite_scalar(hi, f"{name} max")
    if not lo < hi:
        raise ModelError(f"{name} needs min < max, got {lo!r}, {hi!r}")
    return lo, hi


@dataclass(frozen=True, eq=False)
class ModelStructure:
    """Thresholds, creep eigenvalues, sample time and operating range of a modified PI model.

    The operators are referred to the centre of the operating range: the play and creep
    operators act on ``u = x - x_c`` and the inverse superposition on ``v = y - y_c``, with
    ``x_c``, ``y_c`` the midpoints of ``input_range`` and ``output_range`` (docs/model.md, "The
    model on any operating range"). For the paper's symmetric case both centres are 0 and
    this is Eq. (5) and (8) as printed.

    Parameters
    ----------
    play_thresholds : array_like, shape (n+1,)
        r_H of the operators on u [V]; r_H0 = 0, strictly increasing.
    superposition_thresholds : array_like, shape (2l+1,)
        r'_S of the *inverse* superposition on v (ERRATA item 4) [output unit];
        strictly increasing with 0 at the centre index l.
    creep_thresholds : array_like, shape (n_K,)
        r_K >= 0 [V], strictly increasing; may be empty (no creep).
    creep_eigenvalues : array_like, shape (m,)
        a_K [1/s], positive, strictly decreasing (Sec. 2.3).
    sample_time : float
        T_s [s].
    output_unit : str
        Unit of y, for messages and plots.
    input_range : (float, float), optional
        Operating range [x_min, x_max] of the drive [V]; its midpoint is x_c. Default: the
        symmetric range ``+-(n+1)/n * r_Hn`` the paper's thresholds come from.
    output_range : (float, float), optional
        Range [y_min, y_max] of the output the superposition sees [output unit]; its
        midpoint is y_c. Default: ``+-(l+1)/l * r'_Sl``, symmetric about 0.
    offset : bool
        Whether the model has an offset weight w_0 (identified with the others). The
        paper's model has none.
    """

    play_thresholds: np.ndarray
    superposition_thresholds: np.ndarray
    creep_thresholds: np.ndarray
    creep_eigenvalues: np.ndarray
    sample_time: float
    output_unit: str = "V"
    input_range: tuple | None = None
    output_range: tuple | None = None
    offset: bool = False
    creep_gains: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        r_h = finite_vector(self.play_thresholds, "play thresholds", min_length=1)
        if r_h[0] != 0.0:
            raise ModelError(f"play thresholds must start with r_H0 = 0, got {r_h[0]!r}")
        strictly_increasing(r_h, "play thresholds")
        r_s = finite_vector(self.superposition_thresholds, "superposition thresholds", min_length=1)
        if r_s.shape[0] % 2 != 1:
            raise ModelError(f"superposition thresholds need an odd count 2l+1, got {r_s.shape[0]}")
        strictly_increasing(r_s, "superposition thresholds")
        if r_s[r_s.shape[0] // 2] != 0.0:
            raise ModelError(f"superposition thresholds need 0 at the centre, got {r_s[r_s.shape[0] // 2]!r}")
        r_k = finite_vector(self.creep_thresholds, "creep thresholds")
        if r_k.size and r_k[0] < 0:
            raise ModelError(f"creep thresholds must be >= 0, got {r_k[0]!r}")
        strictly_increasing(r_k, "creep thresholds")
        a_k = finite_vector(self.creep_eigenvalues, "creep eigenvalues", min_length=1 if r_k.size else 0)
        if a_k.size and np.any(a_k <= 0):
            raise ModelError("creep eigenvalues must be > 0")
        strictly_increasing(-a_k, "creep eigenvalues (decreasing)")
        ts = finite_scalar(self.sample_time, "sample time")
        if ts <= 0:
            raise ModelError(f"sample time must be > 0, got {ts!r}")
        if self.input_range is None:
            n = r_h.shape[0] - 1
            half = r_h[-1] * (n + 1) / n if n else 1.0
            x_range = (-half, half)
        else:
            x_range = _range(self.input_range, "input range")
        if self.output_range is None:
            l_ = r_s.shape[0] // 2
            half = max(-r_s[0], r_s[-1]) * (l_ + 1) / l_ if l_ else 1.0
            y_range = (-half, half)
        else:
            y_range = _range(self.output_range, "output range")
        if not isinstance(self.offset, (bool, np.bool_)):
            raise ModelError(f"offset must be true or false, got {self.offset!r}")
        for name, value in (("play_thresholds", r_h), ("superposition_thresholds", r_s),
                            ("creep_thresholds", r_k), ("creep_eigenvalues", a_k)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "sample_time", ts)
        object.__setattr__(self, "input_range", (float(x_range[0]), float(x_range[1])))
        object.__setattr__(self, "output_range", (float(y_range[0]), float(y_range[1])))
        object.__setattr__(self, "offset", bool(self.offset))
        gains = creep_gains(a_k, ts)
        gains.setflags(write=False)
        object.__setattr__(self, "creep_gains", gains)

    # operating range -----------------------------------------------------------
    @property
    def input_centre(self) -> float:
        """x_c: the operators act on u = x - x_c [V]."""
        return 0.5 * (self.input_range[0] + self.input_range[1])

    @property
    def output_centre(self) -> float:
        """y_c: the inverse superposition acts on v = y - y_c [output unit]."""
        return 0.5 * (self.output_range[0] + self.output_range[1])

    @property
    def nominal_slope(self) -> float:
        """Input half-span over output half-span [V per output unit]: the scale of w'_S.

        Bounds on the inverse-superposition slopes are relative to it, so they mean the
        same whether y is in volts, micrometres or nanometres.
        """
        return (self.input_range[1] - self.input_range[0]) / (self.output_range[1] - self.output_range[0])

    # sizes ------------------------------------------------------------------
    @property
    def n_play(self) -> int:
        """n + 1 play operators (including r_H0 = 0)."""
        return self.play_thresholds.shape[0]

    @property
    def n_superposition(self) -> int:
        """2l + 1 superposition operators."""
        return self.superposition_thresholds.shape[0]

    @property
    def superposition_centre(self) -> int:
        return self.n_superposition // 2

    @property
    def n_creep(self) -> int:
        return self.creep_thresholds.shape[0]

    @property
    def n_eigenvalues(self) -> int:
        return self.creep_eigenvalues.shape[0]

    @property
    def n_offset(self) -> int:
        """1 with an offset weight w_0, else 0."""
        return int(self.offset)

    @property
    def n_parameters(self) -> int:
        """Length of the identified vector w = (w~_H, w'_S, w_K[, w_0]) of Eq. (8)."""
        return self.n_play - 1 + self.n_superposition + self.n_creep + self.n_offset

    def mismatch(self, other: "ModelStructure", rtol: float = 1e-9) -> str | None:
        """Describe the first difference to ``other``, or ``None`` when they match."""
        for name in ("play_thresholds", "superposition_thresholds", "creep_thresholds", "creep_eigenvalues"):
            a, b = getattr(self, name), getattr(other, name)
            if a.shape != b.shape:
                return f"{name}: {a.shape[0]} values, expected {b.shape[0]}"
            if not np.allclose(a, b, rtol=rtol, atol=0.0):
                return f"{name} differ (max abs difference {np.max(np.abs(a - b)):.3g})"
        if not np.isclose(self.sample_time, other.sample_time, rtol=rtol, atol=0.0):
            return f"sample_time {self.sample_time!r} != {other.sample_time!r}"
        for name in ("input_range", "output_range"):
            a, b = np.array(getattr(self, name)), np.array(getattr(other, name))
            scale = max(float(np.max(np.abs(b))), float(b[1] - b[0]))
            if np.max(np.abs(a - b)) > rtol * scale:
                return f"{name} {tuple(a.tolist())} != {tuple(b.tolist())}"
        if self.output_unit != other.output_unit:
            return f"output unit {self.output_unit!r} != {other.output_unit!r}"
        if self.offset != other.offset:
            return f"offset weight {'present' if self.offset else 'absent'}, expected " \
                   f"{'present' if other.offset else 'absent'}"
        return None

    def __eq__(self, other) -> bool:
        return isinstance(other, ModelStructure) and self.mismatch(other, rtol=0.0) is None

    __hash__ = None


def centred_input(structure: ModelStructure, x: np.ndarray) -> np.ndarray:
    """``u = x - x_c``, what the play and creep operators see (``x`` itself when x_c = 0)."""
    return np.asarray(x, dtype=np.float64) - structure.input_centre


def centred_output(structure: ModelStructure, y: np.ndarray) -> np.ndarray:
    """``v = y - y_c``, what the inverse superposition sees (``y`` itself when y_c = 0)."""
    return np.asarray(y, dtype=np.float64) - structure.output_centre
