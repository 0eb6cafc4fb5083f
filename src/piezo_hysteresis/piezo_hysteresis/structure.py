"""The model structure: everything about an MPI model except its weights."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._checks import ModelError, finite_scalar, finite_vector, strictly_increasing
from .operators import creep_gains


@dataclass(frozen=True, eq=False)
class ModelStructure:
    """Thresholds, creep eigenvalues and sample time of a modified PI model (Eq. 5, 8).

    Parameters
    ----------
    play_thresholds : array_like, shape (n+1,)
        r_H in the input domain [V]; r_H0 = 0, strictly increasing.
    superposition_thresholds : array_like, shape (2l+1,)
        r'_S of the *inverse* superposition, in the output domain (ERRATA item 4);
        strictly increasing with 0 at the centre index l.
    creep_thresholds : array_like, shape (n_K,)
        r_K >= 0 [V], strictly increasing; may be empty (no creep).
    creep_eigenvalues : array_like, shape (m,)
        a_K [1/s], positive, strictly decreasing (Sec. 2.3).
    sample_time : float
        T_s [s].
    output_unit : str
        Unit of y, for messages and plots.
    """

    play_thresholds: np.ndarray
    superposition_thresholds: np.ndarray
    creep_thresholds: np.ndarray
    creep_eigenvalues: np.ndarray
    sample_time: float
    output_unit: str = "V"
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
        for name, value in (("play_thresholds", r_h), ("superposition_thresholds", r_s),
                            ("creep_thresholds", r_k), ("creep_eigenvalues", a_k)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "sample_time", ts)
        gains = creep_gains(a_k, ts)
        gains.setflags(write=False)
        object.__setattr__(self, "creep_gains", gains)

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
    def n_parameters(self) -> int:
        """Length of the identified vector w = (w~_H, w'_S, w_K) of Eq. (8)."""
        return self.n_play - 1 + self.n_superposition + self.n_creep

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
        return None

    def __eq__(self, other) -> bool:
        return isinstance(other, ModelStructure) and self.mismatch(other, rtol=0.0) is None \
            and self.output_unit == other.output_unit

    __hash__ = None
