# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Pick-and-place trajectories of the paper's Sec. 5.2: quintic moves between final states and dwells."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_scalar, finite_vector


def quintic_blend(n_samples: int) -> np.ndarray:
    """Rest-to-rest quintic ``10 s^3 - 15 s^4 + 6 s^5`` at s = k/n, k = 1..n; shape (n,).

    Zero velocity and acceleration at both ends, so moves join dwells smoothly.
    """
    s = np.arange(1, n_samples + 1) / n_samples
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


@dataclass(frozen=True)
class PickAndPlace:
    """Desired output y_d(k): a quintic move to the next final state, then a dwell, repeated.

    Parameters
    ----------
    final_states : sequence of float
        Final states y_{d,f} (sensor volts in the paper: set A {-3, 0, 3}, set B {-3, -1, 0, 1, 3}).
    move_time : (float, float)
        Range of move durations [s]; each move draws one uniformly (final times varied).
    dwell_time : (float, float)
        Range of dwell durations [s].
    order : {"cyclic", "random"}
        Cyclic visits the states back and forth (0, 3, 0, -3, ... for set A); random draws the
        next state uniformly among the others.
    seed : int
        Seed of the draws: the same seed gives the same trajectory.
    sample_time : float
        T_s [s].
    start : float
        y_d before the first move.
    """

    final_states: tuple
    move_time: tuple = (0.4, 1.2)
    dwell_time: tuple = (0.3, 1.0)
    order: str = "random"
    seed: int = 0
    sample_time: float = 1e-3
    start: float = 0.0

    def __post_init__(self):
        states = finite_vector(self.final_states, "final states", min_length=2)
        if np.unique(states).size != states.size:
            raise ModelError("final states must be distinct")
        for name in ("move_time", "dwell_time"):
            lo, hi = (finite_scalar(v, name) for v in getattr(self, name))
            if not 0 <= lo <= hi or (name == "move_time" and lo <= 0):
                raise ModelError(f"{name} needs 0 {'<' if name == 'move_time' else '<='} min <= max, got {lo}, {hi}")
        if self.order not in ("cyclic", "random"):
            raise ModelError(f"order must be 'cyclic' or 'random', got {self.order!r}")
        if finite_scalar(self.sample_time, "sample time") <= 0:
            raise ModelError("sample time must be > 0")
        object.__setattr__(self, "final_states", tuple(float(v) for v in states))

    def _targets(self):
        rng = np.random.default_rng(self.seed)
        states = np.array(self.final_states)
        if self.order == "cyclic":
            # Back and forth through the sorted states, starting from the one nearest `start`.
            ordered = np.sort(states)
            path = np.concatenate([ordered, ordered[-2:0:-1]])
            i = int(np.argmin(np.abs(path - self.start)))
            while True:
                i = (i + 1) % path.size
                yield path[i], rng
        current = self.start
        while True:
            choices = states[states != current]
            current = float(rng.choice(choices))
            yield current, rng

    def segments(self):
        """Endless iterator of (target, move_samples, dwell_samples)."""
        for target, rng in self._targets():
            move = max(1, int(round(rng.uniform(*self.move_time) / self.sample_time)))
            dwell = int(round(rng.uniform(*self.dwell_time) / self.sample_time))
            yield float(target), move, dwell

    def generate(self, n_samples: int) -> np.ndarray:
        """The first ``n_samples`` of y_d, shape (n_samples,)."""
        return TrajectoryStream(self).chunk(0, n_samples)


class TrajectoryStream:
    """Serves consecutive chunks of a :class:`PickAndPlace` (for the planner node).

    Segments are generated as they are needed and only the rest of the current one is kept,
    so memory stays flat over an endless run (a buffer of the whole history grew by 7 MiB
    in 10 minutes, ``bench/memory.py``). The samples are bit for bit those of
    :meth:`PickAndPlace.generate`.
    """

    def __init__(self, trajectory: PickAndPlace):
        self.trajectory = trajectory
        self._segments = trajectory.segments()
        self._level = trajectory.start
        self._pending = np.empty(0)
        self.next_index = 0

    def skip_to(self, index: int) -> None:
        """Advance to sample ``index`` without serving the samples before it (a restarted
        planner resuming a run); ``index`` may not lie behind the stream.
        """
        if index < self.next_index:
            raise ModelError(f"cannot skip back from sample {self.next_index} to {index}")
        while self.next_index < index:
            self.chunk(self.next_index, min(100_000, index - self.next_index))

    def chunk(self, first_index: int, count: int) -> np.ndarray:
        """y_d(first_index .. first_index + count - 1), shape (count,).

        Raises
        ------
        ModelError
            If ``first_index`` is not the sample after the previous chunk (the stream does
            not keep its history) or ``count`` is negative.
        """
        if first_index != self.next_index or count < 0:
            raise ModelError(f"trajectory chunks are consecutive: expected first index {self.next_index} "
                             f"and a count >= 0, got {first_index} and {count}")
        pieces, available = [self._pending], self._pending.size
        while available < count:
            target, move, dwell = next(self._segments)
            piece = np.concatenate([self._level + (target - self._level) * quintic_blend(move), np.full(dwell, target)])
            self._level = target
            pieces.append(piece)
            available += piece.size
        buffer = np.concatenate(pieces) if len(pieces) > 1 else self._pending
        self._pending = buffer[count:].copy()
        self.next_index += count
        return buffer[:count].copy()


def pick_and_place_3d(points, axes=("x", "y", "z"), start=None, **options) -> dict:
    """One :class:`PickAndPlace` per axis whose moves run together between 3-D final states.

    Each axis draws its next state and its move and dwell times from its own generator with
    the same seed; with the states of every axis distinct (and the start one of the points)
    every axis removes the same index and draws the same one, so the axes move at the same
    samples, between the rows of ``points``.

    Parameters
    ----------
    points : array_like, shape (M, len(axes))
        The final states (sensor units), row i is point i; M >= 2.
    start : array_like, shape (len(axes),), optional
        Where the stage rests before the first move; must be one of the points. Default:
        the first point.
    **options
        Passed to every :class:`PickAndPlace` (seed, move_time, dwell_time, sample_time).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != len(axes) or pts.shape[0] < 2:
        raise ModelError(f"points must have shape (M >= 2, {len(axes)}), got {pts.shape}")
    first = pts[0] if start is None else np.asarray(start, dtype=float)
    if not np.any(np.all(pts == first, axis=1)):
        raise ModelError(f"start {first.tolist()} is not one of the points: the axes would draw apart")
    for k, axis in enumerate(axes):
        if np.unique(pts[:, k]).size != pts.shape[0]:
            raise ModelError(f"axis {axis}: the points' coordinates {pts[:, k].tolist()} repeat; every axis needs "
                             "distinct ones to move together")
    return {axis: PickAndPlace(tuple(pts[:, k]), start=float(first[k]), **options) for k, axis in enumerate(axes)}


class Lookahead:
    """Consecutive chunks of a trajectory together with the samples after them (their preview,
    for a compensator that inverts dynamics), from a stream that serves consecutive chunks.

    Beyond the run's ``total`` samples the preview holds the last sample (the stage stops there).
    """

    def __init__(self, stream, total: float = math.inf):
        self.stream, self.total = stream, total
        self._buffer = np.empty(0)
        self._start = 0                  # sample index of _buffer[0]

    def skip_to(self, index: int) -> None:
        self.stream.skip_to(index)
        self._buffer, self._start = np.empty(0), int(index)

    def chunk(self, first: int, count: int, ahead: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(y_d of samples first .. first + count - 1, the ``ahead`` samples after them)."""
        if first != self._start:
            raise ModelError(f"lookahead chunks are consecutive: expected {self._start}, got {first}")
        end = first + count + ahead
        want = int(min(end, self.total))
        have = self._start + self._buffer.size
        if want > have:
            self._buffer = np.concatenate([self._buffer, self.stream.chunk(have, want - have)])
        values = self._buffer[:count].copy()
        preview = self._buffer[count:want - first].copy()
        if preview.size < ahead:
            last = preview[-1] if preview.size else values[-1]
            preview = np.concatenate([preview, np.full(ahead - preview.size, last)])
        self._buffer, self._start = self._buffer[count:], first + count
        return values, preview
