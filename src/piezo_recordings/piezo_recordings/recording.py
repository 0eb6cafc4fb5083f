# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Recordings as CSV files with the header ``t,x,y`` (time [s], drive [V], output)."""
from __future__ import annotations

import csv
import pathlib
import warnings
from dataclasses import dataclass, field

import numpy as np


class RecordingError(ValueError):
    """A recording that cannot be used; the message says why in one line."""


@dataclass(frozen=True)
class Recording:
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    source: str = ""
    #: Further axes' columns ``x_<axis>``, ``y_<axis>`` (several-axis recordings), name -> (N,).
    extra: dict = field(default_factory=dict)

    @property
    def sample_time(self) -> float:
        return float(np.median(np.diff(self.t)))

    @classmethod
    def from_columns(cls, columns, source: str = "arrays") -> "Recording":
        """A recording from columns ``t``, ``x``, ``y`` (and ``x_<axis>``, ``y_<axis>``) of any
        mapping of 1-D arrays (a dict, a pandas DataFrame, a numpy structured array), checked as
        :func:`load_csv` checks a file: finite, of one length, time strictly increasing.
        """
        try:
            names = list(columns.keys()) if hasattr(columns, "keys") else list(columns.dtype.names or ())
        except AttributeError:
            raise RecordingError(f"{source}: give a mapping of columns t, x, y (a dict, a DataFrame, a "
                                 f"structured array), not {type(columns).__name__}") from None
        missing = [c for c in ("t", "x", "y") if c not in names]
        if missing:
            raise RecordingError(f"{source}: no column(s) {', '.join(missing)} (columns: {', '.join(map(str, names))})")
        extra_names = [str(n) for n in names if str(n)[:2] in ("x_", "y_") and len(str(n)) > 2]
        try:
            data = {n: np.asarray(columns[n], dtype=np.float64) for n in ("t", "x", "y", *extra_names)}
        except (TypeError, ValueError) as exc:
            raise RecordingError(f"{source}: columns must be numbers ({exc})") from None
        lengths = {n: v.shape for n, v in data.items()}
        if any(len(shape) != 1 for shape in lengths.values()) or len(set(lengths.values())) != 1:
            raise RecordingError(f"{source}: columns must be 1-D of one length, got shapes "
                                 + ", ".join(f"{n} {shape}" for n, shape in lengths.items()))
        for n, v in data.items():
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                raise RecordingError(f"{source}: column {n} has a NaN or infinite value at index {int(bad[0])}")
        steps = np.diff(data["t"])
        if np.any(steps <= 0):
            raise RecordingError(f"{source}: time does not strictly increase at index "
                                 f"{int(np.flatnonzero(steps <= 0)[0]) + 1}")
        return cls(data["t"], data["x"], data["y"], source, {n: data[n] for n in extra_names})

    def __len__(self) -> int:
        return self.t.shape[0]


def _numbers(fh, cols: list[int]) -> np.ndarray | None:
    """The rest of the file as numbers in ``cols`` (numpy's C parser), or None if a row is not."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)          # "input contained no data"
        try:
            return np.loadtxt(fh, delimiter=",", usecols=cols, ndmin=2, dtype=np.float64)
        except ValueError:
            return None


def _rows(p: pathlib.Path, reader, cols: list[int], extra_names: list[str]) -> list[list[float]]:
    """Row by row after the header, raising with the first line that is not numbers."""
    next(reader, None)
    rows = []
    for line_no, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            rows.append([float(row[c]) for c in cols])
        except (IndexError, ValueError):
            raise RecordingError(f"{p}: line {line_no} is not numbers in {','.join(['t', 'x', 'y'] + extra_names)}: "
                                 f"{','.join(row)[:60]}")
    return rows


def load_csv(path, min_samples: int = 2) -> Recording:
    """Read a ``t,x,y`` CSV; raises :class:`RecordingError` for anything unusable.

    Checked: the file exists and is readable, the header names t, x and y (any order, extra
    columns ignored), every row has numbers in those columns, none is NaN, time strictly
    increases, and there are at least ``min_samples`` rows.
    """
    p = pathlib.Path(path)
    if not p.is_file():
        raise RecordingError(f"{p}: no such file")
    try:
        with p.open(newline="") as fh:
            first = fh.readline()
            header = next(csv.reader([first]), None) if first else None
            if header is None:
                raise RecordingError(f"{p}: empty file")
            names = [h.strip().lower() for h in header]
            missing = [c for c in ("t", "x", "y") if c not in names]
            if missing:
                raise RecordingError(f"{p}: header {','.join(header)} lacks column(s) {','.join(missing)}; "
                                     "expected t,x,y")
            extra_names = [n for n in names if n[:2] in ("x_", "y_") and len(n) > 2]
            cols = [names.index(c) for c in ("t", "x", "y")] + [names.index(n) for n in extra_names]
            data = _numbers(fh, cols)
            if data is None:                     # not all numbers: find the line, row by row
                fh.seek(0)
                rows = _rows(p, csv.reader(fh), cols, extra_names)
                data = np.array(rows, dtype=np.float64)
    except UnicodeDecodeError:
        raise RecordingError(f"{p}: not a text CSV file") from None
    data = data.reshape(-1, 3 + len(extra_names))
    if data.shape[0] < min_samples:
        raise RecordingError(f"{p}: {data.shape[0]} samples, need at least {min_samples}")
    bad = ~np.all(np.isfinite(data), axis=1)
    if np.any(bad):
        raise RecordingError(f"{p}: line {int(np.flatnonzero(bad)[0]) + 2} has a NaN or infinite value")
    t, x, y = data[:, :3].T
    if np.any(np.diff(t) <= 0):
        raise RecordingError(f"{p}: time does not strictly increase at line "
                             f"{int(np.flatnonzero(np.diff(t) <= 0)[0]) + 3}")
    return Recording(t, x, y, str(p), {n: data[:, 3 + i].copy() for i, n in enumerate(extra_names)})

