# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What the diagnosis writes besides its figures: report.json, sim_params.yaml, weights.yaml, report.md."""
from __future__ import annotations

import json
import math
import pathlib

import yaml

from .candidates import stage_field
from .report import Report


def write_json(report: Report, path: pathlib.Path) -> dict:
    """report.json; returns its content."""
    summary = report.to_dict()
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def sim_params(report: Report) -> dict:
    """``piezo_sim stage`` parameters: the accepted effects switched on with their fitted values.

    The effects' parameters map onto the stage's fields one to one (delays and rates in
    seconds and volts, outputs in the recording's unit); a saturation level becomes the
    stage's symmetric limit about the output at the centre of the drive range.
    """
    axis = report.axis
    fields = {"sensor_noise": float(report.noise_rms)}
    for e in report.effects:
        for key, value in e["params"].items():
            field = stage_field(e["name"], key)
            if field is None:
                continue
            fields[field] = float(value)
        if e["name"] == "cross_coupling":
            fields["coupling_axis"] = report.coupling_axis
    axes = [axis] + ([fields["coupling_axis"]] if fields.get("coupling_axis", axis) != axis else [])
    return {"stage": {"ros__parameters": {"axes": axes, axis: fields}}}


class _QuotedStrings(yaml.SafeDumper):
    """Quotes every string: ROS' YAML parser reads a bare ``y`` (the axis) as a boolean."""


_QuotedStrings.add_representer(str, lambda dumper, value: dumper.represent_scalar(
    "tag:yaml.org,2002:str", value, style='"'))


def dump_ros_yaml(data: dict) -> str:
    return yaml.dump(data, Dumper=_QuotedStrings, sort_keys=False)


def write_sim_params(report: Report, path: pathlib.Path) -> None:
    header = ("# piezo_sim stage parameters from `diagnose`: the accepted effects switched on, with their fitted\n"
              "# values, and the recording's noise floor. Use (on top of the stage's own parameters):\n"
              f"#   ros2 run piezo_sim stage --ros-args --params-file {path.name}\n")
    path.write_text(header + dump_ros_yaml(sim_params(report)))


def fmt(v, digits=4) -> str:
    """A number to ``digits`` significant digits, "n/a" for None, NaN and inf."""
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def write_weights(report: Report, path: pathlib.Path) -> pathlib.Path:
    """The free-weight MPI identified on the recording, as a weights file (its structure
    included) for the compensator's ``initial_weights``.
    """
    from piezo_hysteresis.runtime.weights_file import save_weights
    return save_weights(path, report.mpi_weights, {"source": f"diagnose: {report.mpi_name}",
                                                   "nrmse_holdout": report.mpi_nrmse_holdout})


def write_markdown(report: Report, figures: dict, path: pathlib.Path, sources: dict) -> None:
    """report.md: the report for people, with the figures (file name -> caption)."""
    s = report.to_dict()
    lines = [f"# Mismatch diagnosis: {s['verdict']}", ""]
    lines += [f"- real recording: `{sources['real']}`" + (f"; simulation: `{sources['sim']}`" if sources.get('sim')
                                                       else "; no simulation given"),
              f"- nominal model: {s['nominal']['name']}"
              + (f" (surrogate of the simulator: NRMSE {fmt(s['nominal']['surrogate_nrmse'])} against it)"
                 if 'surrogate_nrmse' in s['nominal'] else ""),
              f"- held-out part (no fit sees it): t = {s['holdout']['t_start']:.3f} .. {s['holdout']['t_end']:.3f} s; "
              f"noise floor {fmt(s['noise_rms'])} (output units, rms)",
              f"- held-out NRMSE (about the mean): nominal {fmt(s['nominal']['nrmse_holdout'])}, plain play-operator "
              f"fit {fmt(s['baseline']['plain_play_nrmse_holdout'])}, final {fmt(s['final']['nrmse_holdout'])}"
              + (f"; the simulation as given {fmt(s['sim_as_given']['nrmse_holdout'])}"
                 if 'sim_as_given' in s else ""),
              f"- remaining held-out residual: {fmt(s['final']['residual_rms_over_noise'], 3)} x the noise floor "
              f"(Ljung-Box p = {fmt(s['final']['ljung_box_p'], 2)})", ""]
    if s.get("hysteresis_model"):
        h = s["hysteresis_model"]
        lines += ["## The hysteresis model", "", f"{h['explanation']}: held-out NRMSE {fmt(h['nrmse_before'])} -> "
                  f"{fmt(h['nrmse_after'])} (p = {fmt(h['p_value'], 2)}). The effects below are judged against "
                  "that model. `weights.yaml` holds it.", ""]
    lines += ["## How to read this", "",
              "Each candidate effect is added to the nominal model and fitted on the training part, with the "
              "nominal's own parameters re-fitted alongside; it is accepted only if, on the held-out part, the "
              "error falls significantly against the sensor noise and by at least 1 %, the training BIC agrees, "
              "and its parameters are not at a bound. Candidates the held-out data cannot tell from the winner are "
              "listed as equivalent, with the drive that would separate them; so is a candidate the held-out part "
              "does not confirm but on top of which the effect no longer passes (both explain the same thing). "
              "An effect that shows only in one phase of the drive (creep: while it rests) or one band (a "
              "resonance: near its frequency) must improve the held-out part there, or it is listed as possible. "
              "Effects are reported only if the final model also beats the plain play-operator fit.", ""]
    lines += ["## Accepted effects", ""]
    if s["effects"]:
        lines += ["| effect | parameters | held-out NRMSE before | after | p-value | equivalent |",
                  "|---|---|---|---|---|---|"]
        for e in s["effects"]:
            params = ", ".join(f"{k} = {fmt(v) if not isinstance(v, str) else v}" for k, v in e["params"].items())
            unconfirmed = " (the training part prefers it; held-out unconfirmed)"
            eq = "; ".join(f"{q['name']}{unconfirmed if q.get('unconfirmed') else ''} "
                f"({', '.join(f'{k} = {fmt(v)}' for k, v in q['params'].items() if not isinstance(v, str))}): "
                           f"{q['separating_drive']}" for q in e["equivalent"]) or "-"
            lines.append(f"| {e['name']} | {params} | {fmt(e['nrmse_before'])} | {fmt(e['nrmse_after'])} | "
                         f"{fmt(e['p_value'], 2)} | {eq} |")
        lines.append("")
        for e in s["effects"]:
            training = ", ".join(f"{k} = {fmt(v)}" for k, v in e.get("params_training", {}).items()
                                 if not isinstance(v, str))
            lines.append(f"- {e['name']}: parameters estimated on the {e.get('estimated_on', 'training part')} "
                         f"once the held-out part had accepted it (training part alone: {training or '-'}); "
                         f"chosen by {e.get('chosen_by') or 'held-out error'}"
                         + (f". Evidence: {e['evidence']}." if e.get("evidence") else "."))
    else:
        lines.append("None.")
    if s.get("unconfirmed"):
        lines += ["", "## Possible, not confirmed", "",
                  "Supported by the training part as strongly as an accepted effect must be, but the held-out part "
                  "neither confirms nor refutes them: " + s["unconfirmed"][0]["deciding_drive"] + ".", "",
                  "| candidate | parameters | training NRMSE fall | training BIC change | held-out NRMSE fall |",
                  "|---|---|---|---|---|"]
        for u in s["unconfirmed"]:
            params = ", ".join(f"{k} = {fmt(v) if not isinstance(v, str) else v}" for k, v in u["params"].items())
            lines.append(f"| {u['name']} | {params} | {100 * u['train_nrmse_fall']:.2f} % | {fmt(u['delta_bic'], 4)} "
                         f"| {100 * u['heldout_nrmse_fall']:.2f} % |")
    if s.get("next_experiment"):
        n = s["next_experiment"]
        lines += ["", "## The experiment that settles it", "",
                  f"`next_experiment.csv` (header `t,x`, {n['samples']} samples, {n['duration_s']:.3g} s at this "
                  f"recording's sample time, x {fmt(n['x_min'])} .. {fmt(n['x_max'])} V, slew at most "
                  f"{fmt(n['max_slew_v_per_s'])} V/s: inside what this recording's drive did) has a step with dwells, "
                  "the same amplitude at the recording's rate and at three times it, and a dwell after no step. "
                  "Record the stage under it, open loop, with its simulation beside it, and diagnose that recording. "
                  "What it tells apart:", ""]
        lines += [f"- {r}" for r in n["reasons"]]
    lines += ["", "## Candidates", "", "| candidate | score (held-out NRMSE fall) | p-value | BIC change | decision |",
              "|---|---|---|---|---|"]
    for c in s["candidates"]:
        lines.append(f"| {c['name']} | {100 * (c['score'] or 0):.2f} % | {fmt(c['p_value'], 2)} | "
                     f"{fmt(c['delta_bic'], 4)} | {c['reason']} |")
    lines += ["", "## Where the mismatch sits", ""]
    for key, caption in figures.items():
        lines += [f"![{caption}]({key})", "", f"*{caption}*", ""]
    flagged = [g for g in s["segments"] if g["flagged"]]
    lines += [f"{len(flagged)} of {len(s['segments'])} segments have a residual above 3 x the noise floor."]
    by_phase = report.localisation["by_phase"]
    lines += ["", "| phase | residual rms | samples |", "|---|---|---|"]
    lines += [f"| {p} | {fmt(v['residual_rms'])} | {v['samples']} |" for p, v in by_phase.items()]
    lines += ["", "`sim_params.yaml` switches the accepted effects on in the simulated stage "
              "(`ros2 run piezo_sim stage --ros-args --params-file sim_params.yaml`); `weights.yaml` is the nominal "
              "MPI for the compensator's `initial_weights`.", ""]
    path.write_text("\n".join(lines))
