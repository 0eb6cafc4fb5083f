# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Scan trajectories: raster, Lissajous and spiral, as closed forms of the sample index.

Piezo stages mostly scan: raster lines for microscopy and lithography, Lissajous and spiral
patterns where the turnarounds of a raster cost too much. Each scan here is a function
``y_d(k)`` of the sample index for every axis it moves (so a chunk is evaluated directly,
and a restarted planner resumes anywhere); each starts at rest at ``start`` and blends into
the pattern with a quintic envelope over ``ramp_time``, so no scan begins with a step.

Every scan can be checked against what the stage can do (:func:`check_feasible`): its
range, and its largest rate against the largest the compensator's slew limit allows. A
scan that cannot be followed is refused with the reason before anything moves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_scalar


def smooth_step(s: np.ndarray) -> np.ndarray:
    """The quintic ``10 s^3 - 15 s^4 + 6 s^5`` of s clipped to [0, 1]: 0 -> 1 with zero velocity
    and acceleration at both ends.
    """
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _triangle_integral(u: np.ndarray, period: float) -> np.ndarray:
    """The antiderivative of the unit triangle wave (-1 at 0, +1 at period/2), zero at 0; periodic
    because the wave's mean is zero.
    """
    p = np.mod(u, period)
    half = 0.5 * period
    rising = -p + 2.0 * p**2 / period
    falling = 3.0 * (p - half) - 2.0 * (p**2 - half**2) / period
    return np.where(p <= half, rising, falling)


def smoothed_triangle(t: np.ndarray, period: float, turnaround: float) -> np.ndarray:
    """The unit triangle wave (-1 at t = 0, +1 at period/2) averaged over a window of ``turnaround``
    seconds: straight lines at constant speed, each corner replaced by a parabola (constant
    deceleration), so the velocity is continuous; the corners stay inside, at
    +-(1 - turnaround / period). ``turnaround`` = 0: the sharp triangle.
    """
    if turnaround <= 0:
        p = np.mod(t, period) / period
        return np.where(p <= 0.5, -1.0 + 4.0 * p, 3.0 - 4.0 * p)
    w = 0.5 * turnaround
    return (_triangle_integral(t + w, period) - _triangle_integral(t - w, period)) / turnaround


@dataclass(frozen=True)
class Scan:
    """A scan's common parameters.

    Parameters
    ----------
    axes : tuple of str
        The axes it moves, in the pattern's order (the raster's fast axis first).
    centre : tuple of float
        The pattern's centre per axis (output unit).
    amplitude : tuple of float
        Half the pattern's extent per axis (output unit, > 0).
    sample_time : float
        T_s [s].
    start : tuple of float, optional
        Where the stage rests before the scan (default: the centre).
    ramp_time : float
        The quintic blend from ``start`` into the pattern [s].
    """

    axes: tuple
    centre: tuple
    amplitude: tuple
    sample_time: float = 1e-3
    start: tuple | None = None
    ramp_time: float = 0.5

    def __post_init__(self):
        n = len(self.axes)
        if n < 1 or len(set(self.axes)) != n:
            raise ModelError(f"a scan needs distinct axes, got {self.axes!r}")
        for name in ("centre", "amplitude") + (("start",) if self.start is not None else ()):
            values = tuple(finite_scalar(v, name) for v in getattr(self, name))
            if len(values) != n:
                raise ModelError(f"{name} needs one value per axis {self.axes}, got {len(values)}")
            object.__setattr__(self, name, values)
        if min(self.amplitude) <= 0:
            raise ModelError(f"amplitudes must be > 0, got {self.amplitude}")
        if finite_scalar(self.sample_time, "sample time") <= 0 or finite_scalar(self.ramp_time, "ramp time") < 0:
            raise ModelError("a scan needs sample_time > 0 and ramp_time >= 0")

    def pattern(self, t: np.ndarray) -> dict:
        """Each axis' pattern at times t [s] (the subclasses' job)."""
        raise NotImplementedError

    def values(self, first: int, count: int) -> dict:
        """y_d(first .. first + count - 1) per axis, shape (count,) each."""
        t = (int(first) + np.arange(int(count))) * self.sample_time
        start = self.centre if self.start is None else self.start
        envelope = smooth_step(t / self.ramp_time) if self.ramp_time > 0 else np.ones_like(t)
        return {a: s + envelope * (y - s) for a, s, y in zip(self.axes, start, (self.pattern(t)[a] for a in self.axes))}

    def axis(self, name: str) -> "ScanAxis":
        """One axis of the scan, as a trajectory the planner of that axis streams."""
        if name not in self.axes:
            raise ModelError(f"the scan moves {self.axes}, not {name!r}")
        return ScanAxis(self, name)


@dataclass(frozen=True)
class Raster(Scan):
    """Raster lines: the fast axis a triangle at ``line_rate`` lines per second (one line each
    way a period) with its turnarounds smoothed over ``turnaround`` of a line; the slow axis
    steps one pitch per line during the turnaround (``slow="step"``) or ramps through the
    frame at constant speed (``slow="ramp"``), ``lines`` lines up and as many back.
    """

    line_rate: float = 10.0
    lines: int = 16
    turnaround: float = 0.1
    slow: str = "step"

    def __post_init__(self):
        super().__post_init__()
        if len(self.axes) != 2:
            raise ModelError(f"a raster moves two axes (fast, slow), got {self.axes!r}")
        if not 0.1 <= finite_scalar(self.line_rate, "line rate") <= 200.0:
            raise ModelError(f"line_rate must be within 0.1-200 Hz, got {self.line_rate}")
        if int(self.lines) < 2:
            raise ModelError(f"a raster needs at least 2 lines, got {self.lines}")
        if not 0.0 <= finite_scalar(self.turnaround, "turnaround") < 1.0:
            raise ModelError(f"turnaround is a fraction of a line within [0, 1), got {self.turnaround}")
        if self.slow not in ("step", "ramp"):
            raise ModelError(f"slow must be 'step' or 'ramp', got {self.slow!r}")

    @property
    def line_time(self) -> float:
        return 1.0 / self.line_rate

    def pattern(self, t: np.ndarray) -> dict:
        fast, slow = self.axes
        line = self.line_time
        tau = self.turnaround * line
        y_fast = smoothed_triangle(t, 2.0 * line, tau)
        last = int(self.lines) - 1
        if self.slow == "ramp":
            y_slow = smoothed_triangle(t, 2.0 * last * line, tau)
        else:
            # One step per turnaround (at t = m * line), blended over it; up `lines`, then back.
            u = (t - line + 0.5 * tau) / line
            m = np.floor(u)
            blend = smooth_step((u - m) * line / tau) if tau > 0 else (u - m >= 0).astype(float)
            count = np.where(u >= 0, m + blend, 0.0)
            folded = np.mod(count, 2 * last)
            y_slow = -1.0 + 2.0 * np.where(folded <= last, folded, 2 * last - folded) / last
        (cf, cs), (af, as_) = self.centre, self.amplitude
        return {fast: cf + af * y_fast, slow: cs + as_ * y_slow}


@dataclass(frozen=True)
class Lissajous(Scan):
    """``y_a = c_a + A_a sin(2 pi f_a t + phi_a)`` per axis (frequencies [Hz], phases [rad])."""

    frequencies: tuple = (10.0, 11.0)
    phases: tuple = (0.0, math.pi / 2)

    def __post_init__(self):
        super().__post_init__()
        if len(self.frequencies) != len(self.axes) or len(self.phases) != len(self.axes):
            raise ModelError("a Lissajous scan needs one frequency and one phase per axis")
        if min(self.frequencies) <= 0:
            raise ModelError(f"frequencies must be > 0, got {self.frequencies}")

    def pattern(self, t: np.ndarray) -> dict:
        return {a: c + amp * np.sin(2 * np.pi * f * t + ph) for a, c, amp, f, ph in
                zip(self.axes, self.centre, self.amplitude, self.frequencies, self.phases)}


@dataclass(frozen=True)
class Spiral(Scan):
    """A constant-angular-velocity spiral: ``revolutions_per_s`` turns a second, the radius out from
    the centre to ``amplitude`` and back in over ``period`` seconds (smoothed at both ends).
    """

    revolutions_per_s: float = 20.0
    period: float = 2.0

    def __post_init__(self):
        super().__post_init__()
        if len(self.axes) != 2:
            raise ModelError(f"a spiral moves two axes, got {self.axes!r}")
        if finite_scalar(self.revolutions_per_s, "revolutions") <= 0 or finite_scalar(self.period, "period") <= 0:
            raise ModelError("a spiral needs revolutions_per_s > 0 and period > 0")

    def pattern(self, t: np.ndarray) -> dict:
        # (the smoothing rounds the triangle's corners to +-0.9: scaled so the radius spans 0...1)
        radius = 0.5 * (1.0 + smoothed_triangle(t, self.period, 0.1 * self.period) / 0.9)
        angle = 2 * np.pi * self.revolutions_per_s * t
        (a, b), (ca, cb), (ra, rb) = self.axes, self.centre, self.amplitude
        return {a: ca + ra * radius * np.sin(angle), b: cb + rb * radius * np.cos(angle)}


class ScanAxis:
    """One axis of a :class:`Scan` as a trajectory the planner streams (``chunk``, ``skip_to``)."""

    def __init__(self, scan: Scan, name: str):
        self.scan, self.name = scan, name

    def chunk(self, first_index: int, count: int) -> np.ndarray:
        return self.scan.values(first_index, count)[self.name]

    def skip_to(self, index: int) -> None:
        """Nothing to do: a closed form is evaluated at any sample."""

    def generate(self, n_samples: int) -> np.ndarray:
        return self.chunk(0, n_samples)


class Samples:
    """A user's own y_d, sample by sample (``run_loop --trajectory FILE``); after its last
    sample the last value is held.

    Parameters
    ----------
    values : ndarray, shape (N,)
        y_d(0 .. N - 1), finite.
    """

    def __init__(self, values: np.ndarray):
        v = np.asarray(values, dtype=np.float64)
        if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)):
            raise ModelError("a trajectory needs at least 2 finite samples in one column")
        self.values = v

    @classmethod
    def from_csv(cls, path, sample_time: float, column: str = "y") -> "Samples":
        """A CSV file with a header ``t,<column>`` at the loop's sample time (uniform, from any t0)."""
        import pathlib
        path = pathlib.Path(path)
        try:
            header = path.read_text().splitlines()[0].strip().split(",")
        except (OSError, IndexError) as exc:
            raise ModelError(f"{path}: cannot read a trajectory ({exc})") from exc
        if "t" not in header or column not in header:
            raise ModelError(f"{path}: the header must name t and {column} (got {','.join(header)})")
        try:
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except ValueError as exc:
            raise ModelError(f"{path}: not a numeric CSV ({exc})") from exc
        t, v = data[:, header.index("t")], data[:, header.index(column)]
        steps = np.diff(t)
        if steps.size == 0:
            raise ModelError(f"{path}: a trajectory needs at least 2 samples")
        if not np.allclose(steps, sample_time, rtol=1e-3, atol=1e-9):
            raise ModelError(f"{path}: samples must be {sample_time:g} s apart (the loop's sample time), got "
                             f"{float(np.min(steps)):g}...{float(np.max(steps)):g} s")
        return cls(v)

    def chunk(self, first_index: int, count: int) -> np.ndarray:
        idx = np.minimum(int(first_index) + np.arange(int(count)), self.values.size - 1)
        return self.values[idx]

    def skip_to(self, index: int) -> None:
        """Nothing to do: any sample can be served."""

    def generate(self, n_samples: int) -> np.ndarray:
        return self.chunk(0, n_samples)


def rate_and_range(values: np.ndarray, sample_time: float) -> tuple[float, float, float]:
    """(min, max, largest |dy/dt|) of a trajectory's samples."""
    v = np.asarray(values, dtype=np.float64)
    rate = float(np.max(np.abs(np.diff(v)))) / sample_time if v.size > 1 else 0.0
    return float(np.min(v)), float(np.max(v)), rate


def check_feasible(name: str, values: np.ndarray, sample_time: float, y_limits: tuple[float, float],
                   max_rate: float) -> None:
    """Refuse a trajectory the stage cannot follow: outside ``y_limits`` (output unit) or faster
    than ``max_rate`` (output unit per second; the compensator's slew limit times the stage's
    gain). Raises ModelError with the reason.
    """
    lo, hi, rate = rate_and_range(values, sample_time)
    if not np.all(np.isfinite(values)):
        raise ModelError(f"{name}: the trajectory has non-finite samples")
    if lo < y_limits[0] or hi > y_limits[1]:
        raise ModelError(f"{name}: the trajectory spans {lo:.4g}...{hi:.4g}, outside the stage's range "
                         f"{y_limits[0]:.4g}...{y_limits[1]:.4g}")
    if max_rate > 0 and rate > max_rate:
        raise ModelError(f"{name}: the trajectory moves at up to {rate:.4g} per s, faster than the compensator's "
                         f"slew limit allows ({max_rate:.4g} per s): lower the line rate or the amplitude")
