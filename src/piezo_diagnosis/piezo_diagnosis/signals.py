# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis' input: a real recording and, optionally, the simulation of the same drive.

Both come as CSV files (``t,x,y``; further axes as ``x_<axis>,y_<axis>``) or as rosbag2
recordings the project wrote (``<axis>/command`` and ``<axis>/measured``). Everything
that makes them unusable raises :class:`~piezo_recordings.recording.RecordingError` with
one line saying why.
"""
from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis.identification.recording_fit import drive_start
from piezo_hysteresis.sim.stage import AXES

from piezo_recordings.recording import Recording, RecordingError, load_csv

MIN_SAMPLES = 1000        # shorter recordings cannot be split into training and held-out parts


@dataclass(frozen=True)
class Signals:
    t: np.ndarray                       # (N,) [s]
    x: np.ndarray                       # (N,) drive [V]
    y: np.ndarray                       # (N,) measured output (recording's unit)
    sample_time: float                  # [s]
    y_sim: np.ndarray | None = None     # (N,) simulation of the same drive
    y_other: np.ndarray | None = None   # (N,) another axis' recorded output (cross-coupling)
    coupling_axis: str = ""
    source: str = ""
    #: Every other axis' recorded output, axis -> (N,); the diagnosis picks the coupling axis
    #: among them (selection.choose_coupling_axis), y_other/coupling_axis being the first until then.
    others: dict | None = None


def drive_changes(x: np.ndarray) -> np.ndarray:
    """Indices k at which the drive changes from sample k to k + 1 (by more than 1e-9 of its
    span): between two of them, and before the first, it holds.
    """
    return np.flatnonzero(np.abs(np.diff(x)) > 1e-9 * max(float(np.ptp(x)), 1e-300))


def driven_from(x: np.ndarray, train: slice, margin: int) -> int:
    """The first training sample a fit uses: where the drive starts (an idle lead-in before it
    only advances the operator state), but at least ``margin`` samples before the training part ends.
    """
    return max(int(train.start or 0), min(drive_start(x), train.stop - margin))


def _from_bag(path: pathlib.Path, axis: str) -> Recording:
    from piezo_recordings.bag import read_loop_bag
    try:
        bag = read_loop_bag(path, axis)
    except Exception as exc:  # rosbags raises several types for unreadable bags
        raise RecordingError(f"{path}: not a readable rosbag2 recording ({type(exc).__name__}: {exc})") from None
    tracks = {topic.lstrip("/"): tr for topic, tr in bag.tracks.items()}
    cmd, meas = tracks.get(f"{axis}/command"), tracks.get(f"{axis}/measured")
    if cmd is None or meas is None:
        raise RecordingError(f"{path}: no {axis}/command and {axis}/measured topics for axis {axis!r} "
                             f"(topics: {', '.join(sorted(tracks)) or 'none'})")
    n = min(cmd.values.shape[0], meas.values.shape[0])
    both = cmd.present[:n] & meas.present[:n]
    if not np.any(both):
        raise RecordingError(f"{path}: axis {axis!r} has no sample with both command and measurement")
    last = int(np.flatnonzero(both)[-1]) + 1
    if not np.all(both[:last]):
        raise RecordingError(f"{path}: {int(np.sum(~both[:last]))} samples of axis {axis!r} are missing; "
                             "the diagnosis needs an unbroken recording")
    ts = cmd.sample_time if np.isfinite(cmd.sample_time) and cmd.sample_time > 0 else 1e-3
    extra = {}
    topics = {t.split("/")[1] for t in bag.counts if t.count("/") == 2 and t.endswith("/measured")}
    for other in sorted(topics - {axis}):
        # The bag's other axes (a 3-axis run), for cross-coupling: only if recorded without a gap.
        other_bag = read_loop_bag(path, other)
        o_cmd, o_meas = other_bag.tracks.get(f"/{other}/command"), other_bag.tracks.get(f"/{other}/measured")
        if (o_cmd is not None and o_meas is not None and min(o_cmd.values.shape[0], o_meas.values.shape[0]) >= last
                and np.all(o_cmd.present[:last] & o_meas.present[:last])):
            extra[f"x_{other}"], extra[f"y_{other}"] = o_cmd.values[:last].copy(), o_meas.values[:last].copy()
    return Recording(np.arange(last) * ts, cmd.values[:last].copy(), meas.values[:last].copy(), str(path),
                     extra)


def load(path, axis: str = "x") -> Recording:
    """A CSV file or a rosbag2 directory / .mcap file."""
    p = pathlib.Path(path)
    if not p.exists():
        raise RecordingError(f"{p}: no such file")
    if p.is_dir() or p.suffix in (".mcap", ".db3"):
        return _from_bag(p, axis)
    return load_csv(p, min_samples=1)


def prepare(real: Recording, sim: Recording | None = None, axis: str = "x") -> Signals:
    """Check and combine the recordings: same drive, evenly sampled, long enough, finite."""
    if axis not in AXES:
        raise RecordingError(f"axis {axis!r}: choose one of {', '.join(AXES)}")
    n = len(real)
    if n < MIN_SAMPLES:
        raise RecordingError(f"{real.source}: {n} samples is too short to split into training and held-out parts "
                             f"(need at least {MIN_SAMPLES})")
    dt = np.diff(real.t)
    ts = float(np.median(dt))
    if np.max(np.abs(dt - ts)) > 0.05 * ts:
        k = int(np.argmax(np.abs(dt - ts)))
        raise RecordingError(f"{real.source}: uneven sampling at t = {real.t[k]:.6g} s (step {dt[k]:.3g} s, "
                             f"median {ts:.3g} s); resample it first")
    if not np.ptp(real.x) > 0:
        raise RecordingError(f"{real.source}: the drive x is constant; nothing to diagnose")
    y_sim = None
    if sim is not None:
        if len(sim) != n:
            raise RecordingError(f"{sim.source}: {len(sim)} samples, but {real.source} has {n}: "
                                 "not the same drive signal")
        tol = 1e-6 * max(1.0, float(np.max(np.abs(real.x))))
        if np.max(np.abs(sim.t - real.t)) > 0.05 * ts:
            raise RecordingError(f"{sim.source}: time stamps differ from {real.source}")
        if np.max(np.abs(sim.x - real.x)) > tol:
            k = int(np.argmax(np.abs(sim.x - real.x)))
            raise RecordingError(f"{sim.source}: different drive signal from {real.source} "
                                 f"(x = {sim.x[k]:.6g} vs {real.x[k]:.6g} at t = {real.t[k]:.6g} s)")
        y_sim = sim.y
    coupled, coupling_axis = None, ""
    others = {a: real.extra[f"y_{a}"] for a in sorted({k[2:] for k in real.extra if k.startswith("y_")} - {axis})}
    if others:
        # Other axes' recorded outputs: cross-coupling is fitted as a gain on one of them (output
        # unit per output unit of that axis; for sensors of the same gain, displacement per
        # displacement). The diagnosis chooses which (selection.choose_coupling_axis); the first until then.
        coupling_axis = next(iter(others))
        coupled = others[coupling_axis]
    return Signals(real.t - real.t[0], real.x, real.y, ts, y_sim, coupled, coupling_axis, real.source,
                   others or None)
