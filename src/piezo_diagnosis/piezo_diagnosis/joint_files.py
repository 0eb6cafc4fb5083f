# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The files of a joint diagnosis (:class:`~.joint.JointReport`): report.json and report.md."""
from __future__ import annotations

import json
import pathlib

from .joint import JointReport


def _scores(values) -> str:
    return ", ".join(f"{100 * v:.1f} %" for v in values) or "-"


def _params(params: dict) -> str:
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in params.items())


def markdown(report: JointReport) -> str:
    """report.md: the recordings, the effects they share, and what each explains where."""
    d = report.to_dict()
    lines = [f"# Joint diagnosis of {len(d['recordings'])} recordings", "", f"**{d['verdict']}**", "",
             "One stage: every effect's parameters are fitted once on all training parts (each recording's "
             "residual divided by its own noise floor); each recording keeps its nominal, its offset, gain and "
             "initial state. Scores are the fall of the held-out NRMSE: within each recording, pooled, and "
             "across recordings (fitted on the others only, predicting this one).", "",
             "| # | recording | nominal | samples | noise rms | held-out NRMSE nominal | final |",
             "|---|---|---|---|---|---|---|"]
    for i, r in enumerate(d["recordings"], 1):
        lines.append(f"| {i} | {r['source']} | {r['nominal']} | {r['samples']} | {r['noise_rms']:.3g} | "
                     f"{r['nrmse_holdout_nominal']:.5f} | {r['nrmse_holdout_final']:.5f} |")
    lines += ["", "## Effects", ""]
    if d["effects"]:
        lines += ["| effect | shared parameters | pooled | per recording | across recordings | equivalent |",
                  "|---|---|---|---|---|---|"]
        for e in d["effects"]:
            lines.append(f"| {e['name']} | {_params(e['params'])} | {100 * e['joint_score']:.1f} % | "
                         f"{_scores(e['score_per_recording'])} | {_scores(e['score_across_recordings'])} | "
                         f"{', '.join(e['equivalent']) or '-'} |")
    else:
        lines.append("None passed.")
    lines += ["", "## Every candidate (last round it was tried in)", "",
              "| candidate | pooled | per recording | across recordings | decision |", "|---|---|---|---|---|"]
    for name, tr in d["tried"].items():
        lines.append(f"| {name} | {100 * tr['joint_score']:.1f} % | {_scores(tr['score_per_recording'])} | "
                     f"{_scores(tr['score_across_recordings'])} | {tr['reason']} |")
    return "\n".join(lines) + "\n"


def write(report: JointReport, out) -> pathlib.Path:
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(report.to_dict(), indent=2) + "\n")
    (out / "report.md").write_text(markdown(report))
    return out
