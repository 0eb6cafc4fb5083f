# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Tracking results of a recorded run: sample accounting, NRMSE per database, a Fig. 6-style plot."""
from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis import nrmse
from piezo_hysteresis.sim.stage import AMPLIFIERS, AxisPlant

from piezo_recordings.bag import LoopBag


def nrmse_measured(desired: np.ndarray, actual: np.ndarray) -> float:
    """Eq. (10) over the samples that were measured (finite in both); NaN if none was, or if
    y_d is all zero there. A recorded run may have lost samples (NaN in the bag's track).
    """
    measured = np.isfinite(desired) & np.isfinite(actual)
    if not measured.any() or not np.any(desired[measured]):
        return float("nan")
    return nrmse(desired[measured], actual[measured])


@dataclass
class TrackingReport:
    """A recorded run's tracking; samples lost on the way are NaN in ``y`` and left out of
    every figure (``missing`` says which, per topic).
    """

    y_desired: np.ndarray
    y: np.ndarray
    y_uncompensated: np.ndarray
    database_size: int
    sample_time: float
    missing: dict            # topic -> missing sample indices

    def nrmse(self, start_database: int = 0) -> float:
        k0 = start_database * self.database_size
        return nrmse_measured(self.y_desired[k0:], self.y[k0:])

    def nrmse_uncompensated(self, start_database: int = 0) -> float:
        k0 = start_database * self.database_size
        measured = np.isfinite(self.y[k0:])       # the same samples as the compensated figure
        return nrmse_measured(self.y_desired[k0:][measured], self.y_uncompensated[k0:][measured])

    def per_database(self, signal: np.ndarray) -> np.ndarray:
        """Eq. (10) per database over its measured samples, shape (N // N_k,); NaN where none was."""
        n_k = self.database_size
        measured = np.isfinite(self.y)
        return np.array([nrmse_measured(self.y_desired[i:i + n_k], np.where(measured[i:i + n_k], signal[i:i + n_k],
                                                                            np.nan))
                         for i in range(0, self.y_desired.shape[0] // n_k * n_k, n_k)])

    @property
    def unmeasured(self) -> int:
        """Samples of y_d with no measurement in the bag."""
        return int(np.count_nonzero(~np.isfinite(self.y)))


def stage_fields(stage_params: str, axis: str) -> dict:
    """The axis' fields a further stage parameter file sets (``run_loop --stage-params``; e.g.
    diagnose's sim_params.yaml), {} without one: the uncompensated reference runs the same stage.
    """
    if not stage_params:
        return {}
    from piezo_experiments.params_files import read_parameters
    values = read_parameters("/stage", [stage_params])
    return {key.split(".", 1)[1]: value for key, value in values.items() if key.startswith(f"{axis}.")}


def uncompensated_response(y_desired: np.ndarray, axis: str, seed: int, stage: str = "bipolar",
                           fields: dict | None = None) -> np.ndarray:
    """The same stage (same parameters, ``fields`` changed, same noise seed) driven by the
    compensator before any weights: x = x_c + (y_d - y_c) / nominal gain, within the amplifier
    range and slew limit (the offline 'uncompensated' run; x = y_d / gain for the paper's
    bipolar stage).
    """
    from piezo_experiments.experiment import loop_setup
    params = AMPLIFIERS[stage][axis]
    params = dataclasses.replace(params, seed=params.seed + 1000 * seed, **(fields or {}))
    x = loop_setup(stage).compensator(1000).command(np.asarray(y_desired, dtype=np.float64))
    _, y = AxisPlant(params).run(x)
    return y


def report_from_bag(bag: LoopBag, axis: str, database_size: int, seed: int = 0, stage: str = "bipolar",
                    fields: dict | None = None) -> TrackingReport:
    desired = bag.tracks[f"/{axis}/desired"]
    measured = bag.tracks[f"/{axis}/measured"]
    n = min(desired.values.shape[0], measured.values.shape[0])
    missing = {topic: track.missing for topic, track in bag.tracks.items()}
    y_d, y = desired.values[:n], measured.values[:n]
    return TrackingReport(y_d, y, uncompensated_response(y_d, axis, seed, stage, fields), database_size,
                          1e-3, missing)


@dataclass
class AxisSummary:
    """What a run left in its bag for one axis: messages, samples lost, tracking."""

    axis: str
    messages: int
    lost: dict               # topic -> samples lost (never recorded) within the desired samples sent
    databases: int
    weights: int
    samples: int             # desired samples sent
    report: TrackingReport

    @property
    def lost_total(self) -> int:
        return sum(self.lost.values())

    def line(self) -> str:
        """One line: messages, losses, NRMSE from database 3 against uncompensated."""
        comp, unc = self.report.nrmse(3), self.report.nrmse_uncompensated(3)
        tracking = (f"NRMSE from database 3: {comp:.4f} vs {unc:.4f} uncompensated ({unc / comp:.0f} x)"
                    if np.isfinite(comp) and np.isfinite(unc) and comp > 0 else
                    "NRMSE from database 3: n/a (fewer than four databases measured)")
        lost = ", ".join(f"{t} {n}" for t, n in self.lost.items()) if self.lost_total else "none"
        return (f"axis {self.axis}: {self.samples} samples, {self.messages} messages, {self.databases} databases, "
                f"{self.weights} weight messages; samples lost: {lost}; {tracking}")


def summarise_run(bag_path, axes, database_size: int, seed: int = 0, stage: str = "bipolar", stage_params: str = ""
                  ) -> list[AxisSummary]:
    """Every axis of a recorded run (``bag_path`` closed), from the bag alone (and the stage's
    further parameter file, for the uncompensated reference).
    """
    from piezo_recordings.bag import read_loop_bag
    out = []
    for axis in axes:
        bag = read_loop_bag(bag_path, axis)
        report = report_from_bag(bag, axis, database_size, seed, stage, stage_fields(stage_params, axis))
        sent = report.y_desired.shape[0]
        lost = {}
        for name in ("desired", "command", "measured"):
            track = bag.tracks.get(f"/{axis}/{name}")
            present = np.zeros(sent, dtype=bool) if track is None else np.pad(
                track.present[:sent], (0, max(0, sent - track.present.shape[0])))
            lost[name] = int(np.count_nonzero(~present))
        out.append(AxisSummary(axis, sum(n for t, n in bag.counts.items() if t.startswith(f"/{axis}/")), lost,
                               len(bag.databases), len(bag.weights), sent, report))
    return out


def summarise_drive(bag_path, axes) -> tuple[list[str], int]:
    """An open-loop run (``run_loop --drive``): per axis the samples commanded and the measured
    ones lost; (lines, samples lost in all).
    """
    from piezo_recordings.bag import read_loop_bag
    lines, lost_total = [], 0
    for axis in axes:
        bag = read_loop_bag(bag_path, axis)
        command, measured = bag.tracks[f"/{axis}/command"], bag.tracks.get(f"/{axis}/measured")
        sent = command.values.shape[0]
        got = 0 if measured is None else int(np.count_nonzero(measured.present[:sent]))
        lost = int(command.missing.size) + sent - got
        lost_total += lost
        lines.append(f"axis {axis}: drive of {sent} samples sent open loop, {got} measured; samples lost: "
                     f"{lost or 'none'}; diagnose it: ros2 run piezo_diagnosis diagnose --real {bag_path} "
                     f"--axis {axis} --out DIR")
    return lines, lost_total


def plot_tracking(report: TrackingReport, path: pathlib.Path, title: str) -> pathlib.Path:
    """Tracking (top), tracking error (middle), NRMSE per database (bottom), like the paper's Fig. 6."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    t = np.arange(report.y.shape[0]) * report.sample_time
    fig, axes = plt.subplots(3, 1, figsize=(12, 8.5), sharex=False,
                             gridspec_kw={"height_ratios": [3, 2, 1.4]})
    ax = axes[0]
    boundaries = np.arange(report.database_size, report.y.shape[0], report.database_size) * report.sample_time
    for ax_ in axes[:2]:
        for b in boundaries:
            ax_.axvline(b, color="0.85", lw=0.6, zorder=0)
    ax.plot(t, report.y_uncompensated, color="tab:orange", lw=0.8, label="uncompensated")
    ax.plot(t, report.y, color="tab:blue", lw=1.0, label="compensated (online MPI)")
    ax.plot(t, report.y_desired, color="k", lw=0.9, ls="--", label="desired $y_d$")
    ax.set_ylabel("sensor output y [V]")
    ax.set_title(title)
    ax.legend(loc="upper right", ncol=3, fontsize=9)
    ax = axes[1]
    ax.plot(t, report.y_desired - report.y_uncompensated, color="tab:orange", lw=0.7, label="uncompensated")
    ax.plot(t, report.y_desired - report.y, color="tab:blue", lw=0.8, label="compensated")
    ax.set_ylabel("error $y_d - y$ [V]")
    ax.set_xlabel("time [s]   (grey lines: database boundaries)")
    ax.legend(loc="upper right", fontsize=9)
    ax = axes[2]
    idx = np.arange(report.y.shape[0] // report.database_size)
    ax.bar(idx - 0.2, report.per_database(report.y_uncompensated), width=0.4, color="tab:orange",
           label="uncompensated")
    ax.bar(idx + 0.2, report.per_database(report.y), width=0.4, color="tab:blue", label="compensated")
    ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("database")
    ax.set_ylabel("NRMSE")
    ax.legend(loc="upper right", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_path(reports: dict, path: pathlib.Path, start_database: int = 3) -> pathlib.Path:
    """The stage's path from database ``start_database`` on: desired, measured, uncompensated.

    ``reports`` maps axis -> TrackingReport of one run (two axes: a plane, three: 3-D).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = list(reports)
    n = min(r.y.shape[0] for r in reports.values())
    first = min(start_database * next(iter(reports.values())).database_size, n - 1)
    part = {name: {k: getattr(r, k)[first:n] for k in ("y_desired", "y", "y_uncompensated")}
            for name, r in reports.items()}
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d" if len(axes) == 3 else None)
    styles = (("y_uncompensated", "uncompensated", dict(color="tab:orange", lw=0.6, alpha=0.7)),
              ("y", "compensated (online MPI)", dict(color="tab:blue", lw=0.9)),
              ("y_desired", "desired", dict(color="k", lw=0.8, ls="--")))
    for key, label, style in styles:
        ax.plot(*(part[a][key] for a in axes), label=label, **style)
    for setter, a in zip((ax.set_xlabel, ax.set_ylabel, getattr(ax, "set_zlabel", None)), axes):
        setter(f"{a}: sensor output [V]")
    ax.set_title(f"path from database {start_database} on; NRMSE per axis compensated / uncompensated: "
                 + ", ".join(f"{a} {r.nrmse(start_database):.4f} / {r.nrmse_uncompensated(start_database):.4f}"
                             for a, r in reports.items()), fontsize=8)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
