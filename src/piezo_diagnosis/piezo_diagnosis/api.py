# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis from Python: ``diagnose(real, sim)`` on files or arrays, the report as an object.

from piezo_diagnosis import diagnose
report = diagnose("rec.csv", sim="sim.csv")                      # CSV files or rosbag2 bags
report = diagnose({"t": t, "x": x, "y": y}, axis="x")            # arrays (a dict, a DataFrame)
report.verdict, report.effects, report.to_dict()                 # report.json as a dict
diagnose("rec.csv", out="out/diag")                              # and the files the command writes
diagnose_jointly(["a.csv", "b.csv"], sims=["a_sim.csv", "b_sim.csv"])   # several recordings, one stage
"""
from __future__ import annotations

import os
import pathlib

from piezo_hysteresis.physics import invertible
from piezo_hysteresis.runtime.preview import write_dynamics
from piezo_recordings.recording import Recording

from . import files
from .config import DiagnosisConfig
from .diagnosis import run
from .experiment_design import write_csv
from .report import Report
from .signals import load, prepare


def recording(source, axis: str = "x") -> Recording:
    """``source`` as a :class:`~piezo_recordings.recording.Recording`: a path (CSV, rosbag2 bag
    directory, .mcap or .db3 file), a Recording, or a mapping of columns t, x, y.
    """
    if isinstance(source, Recording):
        return source
    if isinstance(source, (str, os.PathLike)):
        return load(source, axis)
    return Recording.from_columns(source)


def diagnose(real, sim=None, *, axis: str = "x", out=None, figures: bool = True,
             config: DiagnosisConfig = DiagnosisConfig(), jobs: int = 1, progress=None) -> Report:
    """Diagnose a recording against a simulation of the same drive (or, without one, against
    the recording's own MPI) and return the :class:`~.report.Report`.

    Parameters
    ----------
    real, sim :
        A path (CSV ``t,x,y``; a rosbag2 recording of the project: the axis' command and
        measured topics), a Recording, or a mapping of columns ``t`` [s], ``x`` [V], ``y``
        (any unit); further axes as ``x_<axis>``, ``y_<axis>``.
    axis : str
        The stage axis recorded (the bag's topics and the project's stage model of it).
    out : path, optional
        Also write report.json, sim_params.yaml, weights.yaml, next_experiment.csv (when the
        report leaves candidates tied), dynamics.yaml (when a delay, an amplifier low-pass or a
        resonance was accepted: the compensator's dynamics_file) and, with ``figures``,
        report.md and its figures there.
    jobs : int
        Processes for the candidates' fits within a round.
    progress : callable, optional
        ``progress(message)`` at every step.

    Raises
    ------
    piezo_recordings.recording.RecordingError
        For input that cannot be diagnosed (the message says why in one line).
    """
    real_rec = recording(real, axis)
    sim_rec = recording(sim, axis) if sim is not None else None
    signals = prepare(real_rec, sim_rec, axis)
    if progress is not None:
        progress(f"{len(signals.t)} samples at {1 / signals.sample_time:.0f} Hz; the training part holds "
                 f"{100 * config.train_fraction:.0f} % of the samples and at least "
                 f"{100 * config.min_train_travel:.0f} % of the drive's travel, the rest is held out")
    report = run(signals, axis, config, max(1, int(jobs)), progress)
    if out is not None:
        write(report, out, figures, sources={"real": _name(real, real_rec), "sim": _name(sim, sim_rec)})
    return report


def diagnose_jointly(reals, sims=None, *, axis: str = "x", out=None, config: DiagnosisConfig = DiagnosisConfig(),
                     jobs: int = 1, progress=None):
    """Several recordings of one stage diagnosed together (:mod:`.joint`): the effects' parameters
    shared, each recording with its own nominal, offset and noise floor. ``sims`` pairs with
    ``reals`` by order (or None: each recording's own MPI is its nominal). Returns the
    :class:`~.joint.JointReport`; with ``out``, writes report.json and report.md there.
    """
    from . import joint_files
    from .joint import run_joint
    from piezo_recordings.recording import RecordingError
    reals = list(reals)
    if sims is not None and len(list(sims)) != len(reals):
        raise RecordingError(f"{len(reals)} recordings but {len(list(sims))} simulations: they pair by order")
    sims = list(sims) if sims is not None else [None] * len(reals)
    signals, sources = [], []
    for real, sim in zip(reals, sims):
        real_rec = recording(real, axis)
        sim_rec = recording(sim, axis) if sim is not None else None
        try:
            signals.append(prepare(real_rec, sim_rec, axis))
        except RecordingError as exc:
            raise RecordingError(f"{_name(real, real_rec)}: {exc}") from exc
        sources.append(_name(real, real_rec))
    if len(signals) < 2:
        raise RecordingError("a joint diagnosis needs at least two recordings")
    report = run_joint(signals, axis, config, sources, progress, max(1, int(jobs)))
    if out is not None:
        joint_files.write(report, out)
    return report


def write(report: Report, out, figures: bool = True, sources: dict | None = None) -> pathlib.Path:
    """The files of a report in ``out``: report.json, sim_params.yaml, weights.yaml[, report.md and figures]."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files.write_json(report, out / "report.json")
    files.write_sim_params(report, out / "sim_params.yaml")
    files.write_weights(report, out / "weights.yaml")
    inverted = {e["name"]: e["params"] for e in report.effects if e["name"] in invertible()}
    if inverted:
        # What the compensator can invert with preview (its dynamics_file), only the accepted effects.
        write_dynamics(out / "dynamics.yaml", inverted, report.axis, (sources or {}).get("real", ""))
    if report.next_experiment is not None:
        write_csv(report.next_experiment, out / "next_experiment.csv")
    if figures:
        from .figures import write_figures
        files.write_markdown(report, write_figures(report, out), out / "report.md", sources or {})
    return out


def _name(source, rec: Recording | None) -> str:
    if source is None:
        return ""
    return str(source) if isinstance(source, (str, os.PathLike)) else rec.source

