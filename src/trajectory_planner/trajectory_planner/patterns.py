# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The planner's trajectory from its parameters: the paper's pick-and-place, a scan, or a user's file.

ROS-free (the node passes its parameter values). Every trajectory is checked against the
stage's range and the rate the compensator's slew limit allows before the node publishes
anything (:func:`piezo_hysteresis.runtime.scans.check_feasible`); a scan of several axes is
one pattern, each axis' planner plays its own coordinate of it (``scan_axes``).
"""
from __future__ import annotations

import math

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.scans import Lissajous, Raster, Samples, Spiral, check_feasible
from piezo_hysteresis.runtime.trajectory import PickAndPlace, TrajectoryStream

PATTERNS = ("pick_and_place", "raster", "lissajous", "spiral", "file")

#: The feasibility check reads at most this much of an endless or long periodic run [s].
CHECKED_SECONDS = 60.0


def trajectory_from(p: dict):
    """(stream, description) for the planner's parameters ``p``; ModelError if impossible."""
    axis, ts = p["axis"], p["sample_time"]
    pattern = p["pattern"]
    if pattern == "pick_and_place":
        trajectory = PickAndPlace(tuple(p["final_states"]), (p["move_time_min"], p["move_time_max"]),
                                  (p["dwell_time_min"], p["dwell_time_max"]), p["order"], p["seed"], ts, p["start"])
        stream = TrajectoryStream(trajectory)
        what = f"{len(trajectory.final_states)} final states {trajectory.final_states}"
        values = trajectory.generate(_checked_samples(p))       # (a stream of its own)
    elif pattern == "file":
        if not p["trajectory_file"]:
            raise ModelError("pattern 'file' needs trajectory_file (a CSV t,y at the loop's sample time)")
        column = p["trajectory_column"]
        stream = Samples.from_csv(p["trajectory_file"], ts, column)
        what = f"{stream.values.size} samples of {'y_d' if column == 'y' else 'the drive x'} from " \
               f"{p['trajectory_file']}"
        values = stream.values
    else:
        scan = _scan(pattern, p)
        if axis not in scan.axes:
            raise ModelError(f"scan_axes {list(scan.axes)} do not include this planner's axis {axis!r}")
        stream = scan.axis(axis)
        what = _describe(pattern, scan, axis)
        values = stream.chunk(0, _checked_samples(p))
    check_feasible(f"axis {axis}, {pattern}", values, ts, tuple(p["y_limits"]), p["max_rate"])
    return stream, what


def _checked_samples(p: dict) -> int:
    seconds = CHECKED_SECONDS if p["duration"] == 0 else min(p["duration"], CHECKED_SECONDS)
    return max(2, int(math.ceil(seconds / p["sample_time"])))


def _scan(pattern: str, p: dict):
    axes = tuple(p["scan_axes"])
    common = dict(axes=axes, centre=tuple(p["scan_centre"]), amplitude=tuple(p["scan_amplitude"]),
                  sample_time=p["sample_time"], start=None, ramp_time=p["ramp_time"])
    if pattern == "raster":
        return Raster(**common, line_rate=p["line_rate"], lines=p["lines"], turnaround=p["turnaround"],
                      slow=p["slow_axis"])
    if pattern == "lissajous":
        n = len(axes)
        return Lissajous(**common, frequencies=tuple(p["frequencies"][:n]), phases=tuple(p["phases"][:n]))
    return Spiral(**common, revolutions_per_s=p["revolutions_per_s"], period=p["spiral_period"])


def _describe(pattern: str, scan, axis: str) -> str:
    if pattern == "raster":
        role = "fast" if axis == scan.axes[0] else "slow"
        return (f"raster of {scan.axes}, {scan.line_rate:g} lines/s, {scan.lines} lines, this axis {role} "
                f"({scan.slow if role == 'slow' else 'triangle'})")
    if pattern == "lissajous":
        return f"Lissajous of {scan.axes} at {scan.frequencies} Hz"
    return f"spiral of {scan.axes}, {scan.revolutions_per_s:g} rev/s, radius period {scan.period:g} s"
