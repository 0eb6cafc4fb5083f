"""What the diagnosis writes: report.json, sim_params.yaml, report.md with its figures."""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import numpy as np
import yaml

from piezo_hysteresis.effects import EFFECT_KEYS, STAGE_FIELDS
from piezo_hysteresis.stage import DEFAULT_AXES

from .core import Diagnosis

#: AxisParameters fields written to sim_params.yaml (the re-calibrated ones and the effects).
SIM_FIELDS = ("sample_time_s", "input_min_v", "input_max_v", "stroke_um", "hysteresis_weight", "hysteresis_decay_v",
              "asymmetry", "stiffening", "creep_weight", "sensor_offset", "sensor_noise")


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
    """``piezo_sim stage`` parameters with the accepted effects switched on and fitted."""
    p = dataclasses.replace(diag.sim_parameters(), sensor_noise=float(diag.noise_rms_))
    fields = {f: getattr(p, f) for f in SIM_FIELDS}
    for name in (e["name"] for e in diag.effects_):
        for key in EFFECT_KEYS[name]:
            fields[STAGE_FIELDS[(name, key)]] = getattr(p, STAGE_FIELDS[(name, key)])
        if name == "cross_coupling":
            fields["coupling_axis"] = p.coupling_axis
    defaults = DEFAULT_AXES[axis]
    # ROS parameter types are strict: a float field must be written as a float.
    typed = {k: (float(v) if isinstance(getattr(defaults, k), float) else v) for k, v in fields.items()}
    axes = [axis] + ([p.coupling_axis] if "coupling_axis" in fields and p.coupling_axis != axis else [])
    return {"stage": {"ros__parameters": {"axes": axes, axis: typed}}}


class _QuotedStrings(yaml.SafeDumper):
    """Quotes every string: ROS' YAML parser reads a bare ``y`` (the axis) as a boolean."""


_QuotedStrings.add_representer(str, lambda dumper, value: dumper.represent_scalar(
    "tag:yaml.org,2002:str", value, style='"'))


def dump_ros_yaml(data: dict) -> str:
    return yaml.dump(data, Dumper=_QuotedStrings, sort_keys=False)


def write_sim_params(diag: Diagnosis, axis: str, path: pathlib.Path) -> None:
    header = ("# piezo_sim stage parameters from `diagnose`: the nominal model re-calibrated on the recording\n"
              "# and the accepted effects switched on. Use:\n"
              f"#   ros2 run piezo_sim stage --ros-args --params-file {path.name}\n")
    path.write_text(header + dump_ros_yaml(sim_params(diag, axis)))


def _fmt(v, digits=4):
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def write_markdown(diag: Diagnosis, summary: dict, figures: dict, path: pathlib.Path, sources: dict) -> None:
    s = summary
    lines = [f"# Mismatch diagnosis: {s['verdict']}", ""]
    lines += [f"- real recording: `{sources['real']}`" + (f"; simulation: `{sources['sim']}`" if sources.get('sim')
                                                       else "; no simulation given: the nominal model calibrated "
                                                            "on the recording stands in for it"),
              f"- held-out part (no fit sees it): t = {s['holdout']['t_start']:.3f} .. {s['holdout']['t_end']:.3f} s; "
              f"noise floor {_fmt(s['noise_rms'])} (output units, rms)",
              f"- held-out NRMSE: nominal model re-calibrated {_fmt(s['nominal']['nrmse_holdout'])}, "
              f"with the accepted effects {_fmt(s['final']['nrmse_holdout'])}"
              + (f"; the simulation as given {_fmt(s['sim_as_given']['nrmse_holdout'])}" if 'sim_as_given' in s else ""),
              f"- remaining held-out residual: {_fmt(s['final']['residual_rms_over_noise'], 3)} x the noise floor "
              f"(Ljung-Box p = {_fmt(s['final']['ljung_box_p'], 2)})", ""]
    lines += ["## How to read this", "",
              "The nominal stage model (MPI hysteresis + creep) is first re-calibrated on the training part, so "
              "that parameters a few per cent off are not reported as missing physics. Each candidate effect is "
              "then added to the stage simulation and fitted on the training part; it is accepted only if, on the "
              "held-out part, the error falls significantly (p below the threshold, a test robust to "
              "autocorrelation) and by at least 1 %, the training BIC agrees, and its parameters are not at a bound. "
              "Accepted effects are listed strongest first.", ""]
    lines += ["## Accepted effects", ""]
    if s["effects"]:
        lines += ["| effect | parameters (± 1 sd) | held-out NRMSE before | after | p-value |", "|---|---|---|---|---|"]
        for e in s["effects"]:
            params = ", ".join(f"{k} = {_fmt(v)} ± {_fmt(e['params_std'].get(k), 2)}" for k, v in e["params"].items())
            lines.append(f"| {e['name']} | {params} | {_fmt(e['nrmse_before'])} | {_fmt(e['nrmse_after'])} | "
                         f"{_fmt(e['p_value'], 2)} |")
    else:
        lines.append("None: " + ("no significant mismatch." if s["verdict"] == "no significant mismatch"
                                 else "the residual is structured, but no candidate explains it."))
    lines += ["", "## Candidates", "", "| candidate | score (held-out NRMSE fall) | p-value | BIC change | decision |",
              "|---|---|---|---|---|"]
    for c in s["candidates"]:
        lines.append(f"| {c['name']} | {100 * (c['score'] or 0):.2f} % | {_fmt(c['p_value'], 2)} | "
                     f"{_fmt(c['delta_bic'], 4)} | {c['reason']} |")
    lines += ["", "## Where the mismatch sits", ""]
    for key, caption in figures.items():
        lines += [f"![{caption}]({key})", "", f"*{caption}*", ""]
    flagged = [g for g in s["segments"] if g["flagged"]]
    lines += [f"{len(flagged)} of {len(s['segments'])} segments have a residual above 3 x the noise floor "
              "(nominal model re-calibrated)."]
    by_phase = diag.localisation_["by_phase"]
    lines += ["", "| phase | residual rms | samples |", "|---|---|---|"]
    lines += [f"| {p} | {_fmt(v['residual_rms'])} | {v['samples']} |" for p, v in by_phase.items()]
    lines += ["", "## Re-calibrated nominal parameters", "", "| parameter | value | ± 1 sd |", "|---|---|---|"]
    lines += [f"| {k} | {_fmt(v, 6)} | {_fmt(s['nominal']['params_std'].get(k), 2)} |"
              for k, v in s["nominal"]["params"].items()]
    lines += ["", "`sim_params.yaml` holds these, with the accepted effects switched on, for "
              "`ros2 run piezo_sim stage --ros-args --params-file sim_params.yaml`.", ""]
    path.write_text("\n".join(lines))


def write_figures(diag: Diagnosis, out: pathlib.Path) -> dict:
    """PNG figures; returns file name -> caption."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sig = diag.signals_
    t, y = sig.t, sig.y
    ho = diag.holdout_
    nominal = diag.nominal_.prediction_
    final = diag.final_.prediction_
    res0 = y - nominal
    figs = {}

    fig, ax = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    ax[0].plot(t, sig.x, lw=0.7, color="k")
    ax[0].set_ylabel("drive x [V]")
    ax[1].plot(t, y, lw=0.7, label="real")
    if sig.y_sim is not None:
        ax[1].plot(t, sig.y_sim, lw=0.7, label="simulation as given")
        ax[1].plot(t, y - sig.y_sim, lw=0.5, label="real - simulation")
    ax[1].plot(t, nominal, lw=0.7, ls="--", label="nominal, re-calibrated")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[1].set_ylabel("output")
    ax[2].plot(t, res0, lw=0.5, color="C3", label="real - nominal (re-calibrated)")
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
    figs["fig_strip.png"] = "Time strip: drive, outputs and the residual of the re-calibrated nominal model"

    loc = diag.localisation_
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    phases = list(loc["by_phase"])
    ax[0, 0].bar(phases, [loc["by_phase"][p]["residual_rms"] for p in phases])
    ax[0, 0].axhline(diag.noise_rms_, color="k", ls=":", label="noise floor")
    ax[0, 0].set_title("residual rms by phase")
    ax[0, 0].legend(fontsize=8)
    for a, key, label in ((ax[0, 1], "by_amplitude", "|x| [V]"), (ax[1, 0], "by_rate", "|dx/dt| [V/s]")):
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
    figs["fig_localise.png"] = "Residual of the re-calibrated nominal model by phase, amplitude, rate and frequency"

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
    ax[0].plot(t[ho], y[ho] - nominal[ho], lw=0.5, label="before (nominal, re-calibrated)")
    ax[0].plot(t[ho], y[ho] - final[ho], lw=0.5, label="after (with accepted effects)")
    ax[0].set_ylabel("held-out residual")
    ax[0].legend(fontsize=8, loc="upper right")
    ax[1].plot(t[ho], y[ho], lw=0.7, color="k", label="real")
    ax[1].plot(t[ho], final[ho], lw=0.7, ls="--", label="simulation with effects")
    ax[1].legend(fontsize=8, loc="upper right")
    ax[1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "fig_holdout.png", dpi=110)
    plt.close(fig)
    figs["fig_holdout.png"] = "Held-out part: residual before and after the accepted effects"
    return figs
