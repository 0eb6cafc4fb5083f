# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Diagnose every recording in a folder, on Dask workers, with one table across them.

    diagnose --batch FOLDER --out DIR [--jobs 2 | --scheduler tcp://host:8786]

What counts as a recording (searched through FOLDER's sub-folders, in sorted order): a
``.csv`` file (t,x,y), a rosbag2 directory (with ``metadata.yaml``, or the ``part_*``
folders of a split recording) and a ``.mcap`` or ``.db3`` file outside a bag. A recording's
simulation is found beside it, never diagnosed alone:

* ``sim.csv`` (or a bag ``sim``) is the simulation of ``real.csv`` (``real``) in the same
  folder: the layout the blind studies write;
* ``NAME.sim.csv`` (``NAME.sim``) is the simulation of ``NAME.csv`` (``NAME``).

Each recording's report goes to ``DIR/<its path below FOLDER, '/' as '__'>/``;
``DIR/summary.md`` and ``DIR/summary.json`` hold the table. A recording that cannot be
used (too short, uneven sampling, unreadable bag, ...) or whose diagnosis fails (a fit
that does not converge) is a row saying why, and the exit code is then 2; the others are
diagnosed all the same.
"""
from __future__ import annotations

import json
import pathlib

import numpy as np

from piezo_hysteresis import ModelError
from piezo_recordings.bag import bag_paths
from piezo_recordings.recording import RecordingError

from . import scale_out
from .api import diagnose
from .files import fmt

SIM_STEMS = {"real": "sim"}


#: Files that are a recording on their own (signals.load reads a lone .mcap or .db3 as a bag).
RECORDING_SUFFIXES = (".csv", ".mcap", ".db3")


def _stem(path: pathlib.Path) -> str:
    return path.name[: -len(path.suffix)] if path.suffix in RECORDING_SUFFIXES else path.name


def _is_bag_dir(path: pathlib.Path) -> bool:
    try:
        bag_paths(path)          # a bag, or the closed parts of a split one
    except FileNotFoundError:
        return False
    return True


def _entries(folder: pathlib.Path, skip: pathlib.Path | None):
    """Every recording-like path below ``folder``: CSV, .mcap and .db3 files, bag directories."""
    for path in sorted(folder.iterdir()):
        if path.is_dir():
            if path == skip:                 # the batch's own output folder
                continue
            if _is_bag_dir(path):
                yield path
            else:
                yield from _entries(path, skip)
        elif path.suffix in RECORDING_SUFFIXES:
            yield path


def find_recordings(folder, skip=None) -> list[tuple[pathlib.Path, pathlib.Path | None]]:
    """(real, sim or None) for every recording below ``folder``, sims paired as the module says.

    ``skip``: a directory not to search (the batch's output when it lies inside ``folder``).
    Raises :class:`RecordingError` when ``folder`` is not a directory or holds no recording.
    """
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise RecordingError(f"{folder}: not a directory")
    entries = list(_entries(folder, pathlib.Path(skip) if skip else None))
    by_stem = {(p.parent, _stem(p)): p for p in entries}
    sims = {}
    for p in entries:
        stem = _stem(p)
        sim_stem = SIM_STEMS.get(stem, f"{stem}.sim")
        if (p.parent, sim_stem) in by_stem:
            sims[p] = by_stem[(p.parent, sim_stem)]
    is_sim = set(sims.values())
    pairs = [(p, sims.get(p)) for p in entries if p not in is_sim]
    if not pairs:
        raise RecordingError(f"{folder}: no recording in it (CSV files, rosbag2 directories, .mcap or .db3 files)")
    return pairs


def _report_dir(folder: pathlib.Path, real: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    rel = real.relative_to(folder)
    return out / "__".join(rel.parent.parts + (_stem(real),))


def _diagnose_one(job) -> dict:
    """One row of the batch: the report's headline figures, or why the recording was unusable."""
    folder, real, sim, out, axis, figures = job
    row = {"recording": str(real.relative_to(folder)), "sim": str(sim.relative_to(folder)) if sim else None,
           "report": str(_report_dir(folder, real, out).relative_to(out))}
    try:
        rep = diagnose(real, sim, axis=axis, out=out / row["report"], figures=figures, jobs=1).to_dict()
    except (RecordingError, ModelError) as exc:
        return {**row, "error": str(exc)}
    except OSError as exc:
        return {**row, "error": f"{exc.filename or ''}: {exc.strerror or exc}"}
    except (RuntimeError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # A fit that fails on this recording (every QP start, a singular system): its row says so,
        # and the batch goes on with the others.
        return {**row, "error": f"the diagnosis failed: {type(exc).__name__}: {exc}"}
    return {**row, "report_file": "report.md" if figures else "report.json", "verdict": rep["verdict"],
            "effects": {e["name"]: e["params"] for e in rep["effects"]},
            "unconfirmed": {u["name"]: u["params"] for u in rep["unconfirmed"]},
            "nominal": rep["nominal"]["name"], "nrmse_nominal": rep["nominal"]["nrmse_holdout"],
            "nrmse_final": rep["final"]["nrmse_holdout"],
            "nrmse_plain_play": rep["baseline"]["plain_play_nrmse_holdout"],
            "noise_rms": rep["noise_rms"], "elapsed_s": rep["elapsed_s"]}


def _params(params: dict) -> str:
    return ", ".join(f"{k} {fmt(v)}" for k, v in params.items())


def markdown(rows: list[dict]) -> str:
    lines = ["| recording | simulation | accepted effects | possible (unconfirmed) | held-out NRMSE: nominal -> "
             "final (plain play) | s |", "|---|---|---|---|---|---|"]
    for r in rows:
        sim = r["sim"] or "-"
        if "error" in r:
            lines.append(f"| {r['recording']} | {sim} | unusable: {r['error']} | | | |")
            continue
        effects = "; ".join(f"{n} ({_params(p)})" for n, p in r["effects"].items()) or "none"
        possible = "; ".join(f"{n} ({_params(p)})" for n, p in r["unconfirmed"].items()) or "-"
        lines.append(f"| [{r['recording']}]({r['report']}/{r['report_file']}) | {sim} | {effects} | {possible} | "
                     f"{fmt(r['nrmse_nominal'])} -> {fmt(r['nrmse_final'])} ({fmt(r['nrmse_plain_play'])}) | "
                     f"{r['elapsed_s']:.0f} |")
    done = [r for r in rows if "error" not in r]
    lines += ["", f"{len(rows)} recordings, {len(done)} diagnosed, {len(rows) - len(done)} unusable; "
              f"{sum(1 for r in done if r['effects'])} with an accepted effect. NRMSE about the held-out part's "
              "mean (the last 35 % of each recording); each recording's verdict is in its report."]
    return "\n".join(lines) + "\n"


def run_batch(folder, out, axis: str = "x", figures: bool = True, jobs: int = 2, scheduler: str | None = None,
              progress: bool = True) -> list[dict]:
    """Diagnose every recording of ``folder`` (``find_recordings``) into ``out``; returns the rows."""
    folder, out = pathlib.Path(folder).resolve(), pathlib.Path(out).resolve()
    pairs = find_recordings(folder, skip=out)
    out.mkdir(parents=True, exist_ok=True)
    work = [(folder, real, sim, out, axis, figures) for real, sim in pairs]
    rows = scale_out.map_in_order(_diagnose_one, work, jobs, scheduler, desc="recordings", progress=progress)
    (out / "summary.json").write_text(json.dumps({"folder": str(folder), "rows": rows}, indent=2) + "\n")
    (out / "summary.md").write_text(f"# Diagnosis of every recording in {folder}\n\n" + markdown(rows))
    return rows
