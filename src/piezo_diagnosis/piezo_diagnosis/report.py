# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What the diagnosis writes: report.json, sim_params.yaml, report.md with its figures."""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import yaml

from .plotting import envelope
from .candidates import STAGE_FIELDS
from .core import Diagnosis


def _clean(obj):
    """JSON-safe: numpy scalars to Python, NaN/inf to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(diag: Diagnosis, path: pathlib.Path, extra: dict | None = None) -> dict:
    summary = _clean({**diag.summary(), **(extra or {})})
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def sim_params(diag: Diagnosis, axis: str) -> dict:
    """``piezo_sim stage`` parameters: the accepted effects switched on with their fitted values.

    The effects' parameters map onto the stage's fields one to one (delays and rates in
    seconds and volts, outputs in the recording's unit); a saturation level becomes the
    stage's symmetric limit about the output at the centre of the drive range.
    """
    fields = {"sensor_noise": float(diag.noise_rms_)}
    for e in diag.effects_:
        for key, value in e["params"].items():
            field = STAGE_FIELDS.get((e["name"], key))
            if field is None:
                continue
            fields[field] = float(value)
        if e["name"] == "cross_coupling":
            fields["coupling_axis"] = diag.signals_.coupling_axis
    axes = [axis] + ([fields["coupling_axis"]] if fields.get("coupling_axis", axis) != axis else [])
    return {"stage": {"ros__parameters": {"axes": axes, axis: fields}}}


class _QuotedStrings(yaml.SafeDumper):
    """Quotes every string: ROS' YAML parser reads a bare ``y`` (the axis) as a boolean."""


_QuotedStrings.add_representer(str, lambda dumper, value: dumper.represent_scalar(
    "tag:yaml.org,2002:str", value, style='"'))


def dump_ros_yaml(data: dict) -> str:
    return yaml.dump(data, Dumper=_QuotedStrings, sort_keys=False)


def write_sim_params(diag: Diagnosis, axis: str, path: pathlib.Path) -> None:
    header = ("# piezo_sim stage parameters from `diagnose`: the accepted effects switched on, with their fitted\n"
              "# values, and the recording's noise floor. Use (on top of the stage's own parameters):\n"
              f"#   ros2 run piezo_sim stage --ros-args --params-file {path.name}\n")
    path.write_text(header + dump_ros_yaml(sim_params(diag, axis)))


def fmt(v, digits=4) -> str:
    """A number to ``digits`` significant digits, "n/a" for None, NaN and inf."""
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def write_weights(diag: Diagnosis, path: pathlib.Path) -> pathlib.Path:
    """The free-weight MPI identified on the recording, as a weights file (its structure
    included) for the compensator's ``initial_weights``.
    """
    from piezo_hysteresis.runtime.weights_file import save_weights
    mpi = diag.mpi_nominal_
    held_out = float(diag.nominal_options_[diag.mpi_key_]["nrmse_holdout"])
    return save_weights(path, mpi.weights, {"source": f"diagnose: {mpi.name}", "nrmse_holdout": held_out})


def write_markdown(diag: Diagnosis, summary: dict, figures: dict, path: pathlib.Path, sources: dict) -> None:
    s = summary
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
                         f"chosen by {e.get('chosen_by') or 'held-out error'}.")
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
    by_phase = diag.localisation_["by_phase"]
    lines += ["", "| phase | residual rms | samples |", "|---|---|---|"]
    lines += [f"| {p} | {fmt(v['residual_rms'])} | {v['samples']} |" for p, v in by_phase.items()]
    lines += ["", "`sim_params.yaml` switches the accepted effects on in the simulated stage "
              "(`ros2 run piezo_sim stage --ros-args --params-file sim_params.yaml`); `weights.yaml` is the nominal "
              "MPI for the compensator's `initial_weights`.", ""]
    path.write_text("\n".join(lines))


def write_figures(diag: Diagnosis, out: pathlib.Path) -> dict:
    """PNG figures; returns file name -> caption."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sig = diag.signals_
    t, y = sig.t, sig.y
    ho = diag.holdout_
    nominal = diag.nominal_refit_
    final = diag.final_prediction_
    res0 = y - nominal
    figs = {}

    fig, ax = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    ax[0].plot(*envelope(t, sig.x), lw=0.7, color="k")
    ax[0].set_ylabel("drive x [V]")
    ax[1].plot(*envelope(t, y), lw=0.7, label="real")
    if sig.y_sim is not None:
        ax[1].plot(*envelope(t, sig.y_sim), lw=0.7, label="simulation as given")
        ax[1].plot(*envelope(t, y - sig.y_sim), lw=0.5, label="real - simulation")
    ax[1].plot(*envelope(t, nominal), lw=0.7, ls="--", label="nominal")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[1].set_ylabel("output")
    ax[2].plot(*envelope(t, res0), lw=0.5, color="C3", label="real - nominal")
    thr = diag.localisation_["flag_threshold"]
    for g in diag.localisation_["segments"]:
        if g["flagged"]:
            ax[2].axvspan(g["t_start"], g["t_end"], color="orange", alpha=0.25, lw=0)
    ax[2].axhline(thr, color="gray", lw=0.5, ls=":")
    ax[2].axhline(-thr, color="gray", lw=0.5, ls=":", label="3 x noise floor")
    for a in ax:
        a.axvspan(t[ho.start], t[-1], color="0.9", zorder=-1)
    ax[2].set_ylabel("residual")
    ax[2].set_xlabel("t [s] (grey: held-out part; orange: segments above 3 x noise)")
    ax[2].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig_strip.png", dpi=110)
    plt.close(fig)
    figs["fig_strip.png"] = "Time strip: drive, outputs and the residual of the nominal model"

    loc = diag.localisation_
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    phases = list(loc["by_phase"])
    ax[0, 0].bar(phases, [loc["by_phase"][p]["residual_rms"] for p in phases])
    ax[0, 0].axhline(diag.noise_rms_, color="k", ls=":", label="noise floor")
    ax[0, 0].set_title("residual rms by phase")
    ax[0, 0].legend(fontsize=8)
    for a, key, label in ((ax[0, 1], "by_amplitude", "|x - median x| [V]"), (ax[1, 0], "by_rate", "|dx/dt| [V/s]")):
        edges = np.array(loc[key]["edges"])
        centres = 0.5 * (edges[:-1] + edges[1:]) if edges.size > 1 else edges
        a.plot(centres, loc[key]["residual_rms"], "o-")
        a.axhline(diag.noise_rms_, color="k", ls=":")
        a.set_xlabel(label)
        a.set_title(f"residual rms by {key.split('_')[1]}")
    spec = loc["spectrum"]
    f = np.array(spec["frequency_hz"])
    ax[1, 1].semilogy(f[1:], np.array(spec["psd"])[1:], lw=0.8, label="residual PSD")
    ax[1, 1].set_xlabel("frequency [Hz]")
    ax2 = ax[1, 1].twinx()
    ax2.plot(f[1:], np.array(spec["coherence"])[1:], color="C1", lw=0.7, label="coherence with x")
    ax2.axhline(spec["coherence_bound"], color="C1", ls=":", lw=0.7)
    ax2.set_ylim(0, 1)
    ax[1, 1].set_title("residual spectrum; coherence with the drive (dotted: 99 % null bound)")
    fig.tight_layout()
    fig.savefig(out / "fig_localise.png", dpi=110)
    plt.close(fig)
    figs["fig_localise.png"] = "Residual of the nominal model by phase, amplitude, rate and frequency"

    names = sorted(diag.trials_, key=lambda n: -diag.trials_[n].score)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    colours = ["C2" if diag.trials_[n].reason == "accepted" else "0.6" for n in names]
    ax.barh(names, [100 * diag.trials_[n].score for n in names], color=colours)
    ax.invert_yaxis()
    ax.set_xlabel("held-out NRMSE fall [%] (green: accepted)")
    fig.tight_layout()
    fig.savefig(out / "fig_candidates.png", dpi=110)
    plt.close(fig)
    figs["fig_candidates.png"] = "Candidates: how much each lowers the held-out error when added"

    fig, ax = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True)
    ax[0].plot(*envelope(t[ho], y[ho] - nominal[ho]), lw=0.5, label="before (nominal)")
    ax[0].plot(*envelope(t[ho], y[ho] - diag.plain_prediction_[ho]), lw=0.5, alpha=0.6, label="plain play-operator fit")
    ax[0].plot(*envelope(t[ho], y[ho] - final[ho]), lw=0.5, label="after (with accepted effects)")
    ax[0].set_ylabel("held-out residual")
    ax[0].legend(fontsize=8, loc="upper right")
    ax[1].plot(*envelope(t[ho], y[ho]), lw=0.7, color="k", label="real")
    ax[1].plot(*envelope(t[ho], final[ho]), lw=0.7, ls="--", label="nominal with the accepted effects")
    ax[1].legend(fontsize=8, loc="upper right")
    ax[1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "fig_holdout.png", dpi=110)
    plt.close(fig)
    figs["fig_holdout.png"] = "Held-out part: residual before and after the accepted effects"
    return figs
