# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis' figures: the time strip, where the residual sits, the candidates, the held-out part."""
from __future__ import annotations

import pathlib

import numpy as np

from .plotting import envelope
from .report import Report


def write_figures(report: Report, out: pathlib.Path) -> dict:
    """PNG figures; returns file name -> caption."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = report.predictions
    sig = p.signals
    t, y = sig.t, sig.y
    ho = p.holdout
    nominal = p.nominal
    final = p.final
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
    thr = report.localisation["flag_threshold"]
    for g in report.localisation["segments"]:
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

    loc = report.localisation
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    phases = list(loc["by_phase"])
    ax[0, 0].bar(phases, [loc["by_phase"][p]["residual_rms"] for p in phases])
    ax[0, 0].axhline(report.noise_rms, color="k", ls=":", label="noise floor")
    ax[0, 0].set_title("residual rms by phase")
    ax[0, 0].legend(fontsize=8)
    for a, key, label in ((ax[0, 1], "by_amplitude", "|x - median x| [V]"), (ax[1, 0], "by_rate", "|dx/dt| [V/s]")):
        edges = np.array(loc[key]["edges"])
        centres = 0.5 * (edges[:-1] + edges[1:]) if edges.size > 1 else edges
        a.plot(centres, loc[key]["residual_rms"], "o-")
        a.axhline(report.noise_rms, color="k", ls=":")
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

    candidates = report.candidates                 # (sorted by their score, highest first)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    colours = ["C2" if c["accepted"] else "0.6" for c in candidates]
    ax.barh([c["name"] for c in candidates], [100 * c["score"] for c in candidates], color=colours)
    ax.invert_yaxis()
    ax.set_xlabel("held-out NRMSE fall [%] (green: accepted)")
    fig.tight_layout()
    fig.savefig(out / "fig_candidates.png", dpi=110)
    plt.close(fig)
    figs["fig_candidates.png"] = "Candidates: how much each lowers the held-out error when added"

    fig, ax = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True)
    ax[0].plot(*envelope(t[ho], y[ho] - nominal[ho]), lw=0.5, label="before (nominal)")
    ax[0].plot(*envelope(t[ho], y[ho] - p.plain[ho]), lw=0.5, alpha=0.6, label="plain play-operator fit")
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
