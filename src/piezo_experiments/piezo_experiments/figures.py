# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Figures of the paper experiment (our Fig. 4, 5, 6 and the weight trajectories) and of a recording fit."""
from __future__ import annotations

import pathlib

import numpy as np

from .closed_loop import LoopRecord

STYLE = {"Nk1000_Nt1": ("tab:red", "$N_k$=1000, $N_t$=1"), "Nk1000_Nt7": ("tab:blue", "$N_k$=1000, $N_t$=7"),
         "Nk4000_Nt1": ("goldenrod", "$N_k$=4000, $N_t$=1"), "Nk4000_Nt7": ("tab:green", "$N_k$=4000, $N_t$=7"),
         "uncompensated": ("0.6", "uncompensated")}
SHOWN_SECONDS = 30.0


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _boundaries(ax, n_k, n, ts, color, t_max):
    for k in range(n_k, n, n_k):
        if k * ts <= t_max:
            ax.axvline(k * ts, color=color, lw=0.6, zorder=0)


def _tracking_figure(records: dict, names: list, set_name: str, title: str, path: pathlib.Path,
                     close_ups: int = 0, ts: float = 1e-3):
    plt = _plt()
    first = records[(set_name, names[0])]
    n = min(first.y.shape[0], int(SHOWN_SECONDS / ts))
    t = np.arange(n) * ts
    rows = 2 + (1 if close_ups else 0)
    fig = plt.figure(figsize=(12, 3.2 * rows + 0.5))
    grid = fig.add_gridspec(rows, max(close_ups, 1))
    ax_track = fig.add_subplot(grid[0, :])
    ax_err = fig.add_subplot(grid[1, :], sharex=ax_track)
    sizes = sorted({records[(set_name, name)].database_size for name in names})
    for ax in (ax_track, ax_err):
        for size, color in zip(sizes, ("0.8", "0.25")):
            _boundaries(ax, size, n, ts, color, t[-1])
    ax_track.plot(t, first.y_desired[:n], "k--", lw=1.0, label="desired $y_d$")
    for name in names:
        rec = records[(set_name, name)]
        color, label = STYLE.get(name, (None, name))
        ax_track.plot(t, rec.y[:n], color=color, lw=0.9, label=f"{label} (NRMSE {rec.nrmse():.4f})")
        ax_err.plot(t, rec.y_desired[:n] - rec.y[:n], color=color, lw=0.8, label=label)
    ax_track.set_ylabel("y [V]")
    ax_track.set_title(title)
    ax_track.legend(loc="upper right", fontsize=8, ncol=2)
    ax_err.set_ylabel("$y_d - y$ [V]")
    ax_err.set_xlabel("time [s]   (vertical lines: database boundaries, grey N_k = 1000, dark N_k = 4000)")
    limit = np.nanmax([np.abs(records[(set_name, nm)].y_desired[first.database_size:n]
                              - records[(set_name, nm)].y[first.database_size:n]).max() for nm in names])
    ax_err.set_ylim(-1.1 * limit, 1.1 * limit)
    if close_ups:
        # Close-ups around the new-database instants with the largest difference between the runs.
        size = max(sizes)
        starts = np.arange(size, n - 400, size)
        if starts.size:
            diff = [np.abs(records[(set_name, names[0])].y[s - 300:s + 700]
                           - records[(set_name, names[-1])].y[s - 300:s + 700]).max() for s in starts]
            # the database boundaries where the two runs differ most
            for i, s in enumerate(sorted(starts[np.argsort(diff)[::-1][:close_ups]])):
                ax = fig.add_subplot(grid[2, i])
                window = slice(max(s - 300, 0), min(s + 700, n))
                for name in names:
                    rec = records[(set_name, name)]
                    ax.plot(t[window], rec.y_desired[window] - rec.y[window], color=STYLE.get(name, (None,))[0], lw=1)
                ax.axvline(s * ts, color="0.25", lw=0.6)
                ax.set_title(f"close-up {chr(ord('a') + i)}: error around the database at {s * ts:.0f} s", fontsize=9)
                ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _weights_figure(records: dict, path: pathlib.Path):
    """Play weights w_H1..w_Hn per database: N_t = 1 jumps, N_t = 7 settles (set B, N_k = 1000)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    for ax, name in zip(axes, ("Nk1000_Nt1", "Nk1000_Nt7")):
        rec = records.get(("B", name))
        if rec is None:
            continue
        weights = [r.weights.play[1:] if r.weights is not None else None for r in rec.results]
        idx = [i for i, w in enumerate(weights) if w is not None]
        if idx:
            matrix = np.array([weights[i] for i in idx])
            ax.plot(idx, matrix, lw=0.9)
        failed = [i for i, w in enumerate(weights) if w is None]
        for i in failed:
            ax.axvline(i, color="tab:red", lw=0.6, ls=":")
        ax.set_title(f"set B, {STYLE[name][1]}: play weights $w_{{Hi}}$ per database"
                     + (f" ({len(failed)} without new weights, dotted)" if failed else ""), fontsize=9)
        ax.set_xlabel("database")
    axes[0].set_ylabel("weight [1]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def paper_figures(records: dict[tuple[str, str], LoopRecord], out: pathlib.Path) -> None:
    have = lambda *names: all(any(k[1] == n for k in records) for n in names)  # noqa: E731
    if have("Nk1000_Nt1", "Nk1000_Nt7"):
        _tracking_figure(records, ["Nk1000_Nt1", "Nk1000_Nt7"], "A",
                         "Fig. 4: set A {-3, 0, 3}, $N_k$ = 1000", out / "fig4.png")
    if have("Nk4000_Nt1", "Nk4000_Nt7"):
        _tracking_figure(records, ["Nk4000_Nt1", "Nk4000_Nt7"], "A",
                         "Fig. 5: set A {-3, 0, 3}, $N_k$ = 4000, with close-ups", out / "fig5.png", close_ups=3)
    if have("Nk1000_Nt7", "Nk1000_Nt1", "Nk4000_Nt1"):
        _tracking_figure(records, ["Nk1000_Nt7", "Nk1000_Nt1", "Nk4000_Nt1"], "B",
                         "Fig. 6: set B {-3, -1, 0, 1, 3}", out / "fig6.png")
    if have("Nk1000_Nt1", "Nk1000_Nt7"):
        _weights_figure(records, out / "fig_weights.png")


def recording_figure(rec, mpi, plain, lead_in: int, train_end: int, path: pathlib.Path,
                     max_points: int = 40_000) -> None:
    """Recorded output, both fits and their residuals over time; long recordings are drawn
    with every k-th sample (at most ``max_points`` per line).
    """
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(12, 6.5), sharex=True)
    step = max(1, len(rec.t) // max_points)
    t, y, mpi, plain = rec.t[::step], rec.y[::step], mpi[::step], plain[::step]
    axes[0].plot(t, y, "k", lw=0.8, label="recorded y")
    axes[0].plot(t, mpi, color="tab:blue", lw=0.8, label="MPI model")
    axes[0].plot(t, plain, color="tab:orange", lw=0.8, ls="--", label="plain play LS")
    axes[1].plot(t, y - mpi, color="tab:blue", lw=0.7, label="MPI residual")
    axes[1].plot(t, y - plain, color="tab:orange", lw=0.7, label="plain play residual")
    for ax in axes:
        ax.axvspan(rec.t[lead_in], rec.t[train_end], color="0.92", zorder=0, label="training part")
        ax.legend(loc="upper left", fontsize=8)
    axes[0].set_ylabel("y")
    axes[1].set_ylabel("residual")
    axes[1].set_xlabel("time [s]" + (f" (every {step}th sample drawn)" if step > 1 else ""))
    axes[0].set_title(f"{pathlib.Path(rec.source).name}: identified on the shaded part, predicted after it")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def scan_figure(runs: dict, y_desired: np.ndarray, sample_time: float, period_samples: int, title: str,
                path: pathlib.Path, start: int = 0, periods_shown: int = 2) -> pathlib.Path:
    """Runs of one scan side by side: the last ``periods_shown`` periods tracked, their error,
    and the error's amplitude spectrum from sample ``start`` on (Welch, one period's frequency
    resolution at least: a scan's error sits at the line rate's harmonics).

    Parameters
    ----------
    runs : dict
        label -> measured y, shape (N,) (NaN where a sample was lost); drawn in this order.
    y_desired : ndarray, shape (N,)
        The scan's y_d.
    period_samples : int
        Samples per period of the scan (a raster: two lines).
    """
    from scipy import signal
    plt = _plt()
    fig, (track, error, spectrum) = plt.subplots(3, 1, figsize=(10, 8.5),
                                                 gridspec_kw={"height_ratios": [3, 2, 2.2]})
    n = y_desired.shape[0]
    last = slice(max(n - periods_shown * period_samples, 0), n)
    t = np.arange(n) * sample_time
    track.plot(t[last], y_desired[last], color="k", lw=1.0, ls="--", label="desired $y_d$")
    segment = max(period_samples, min(n - start, 8 * period_samples))
    for (label, y), colour in zip(runs.items(), ("tab:orange", "tab:blue", "tab:green", "tab:red")):
        e = y_desired - y
        track.plot(t[last], y[last], color=colour, lw=1.0, label=label)
        error.plot(t[last], 1e3 * e[last], color=colour, lw=1.0, label=label)
        part = e[start:]
        part = np.where(np.isfinite(part), part, 0.0)       # a lost sample counts as no error
        f, psd = signal.welch(part, fs=1.0 / sample_time, nperseg=min(segment, part.size), scaling="spectrum")
        spectrum.semilogy(f[1:], 1e3 * np.sqrt(2 * psd[1:]), color=colour, lw=1.0,
                          label=f"{label}: rms {1e3 * np.sqrt(np.mean(part ** 2)):.2f} mV")
    track.set_ylabel("y [V]")
    track.set_title(title, fontsize=10)
    track.legend(loc="upper right", fontsize=8)
    error.set_ylabel("$y_d - y$ [mV]")
    error.set_xlabel("t [s]")
    spectrum.set_xlabel("frequency [Hz]")
    spectrum.set_ylabel("error amplitude [mV]")
    spectrum.set_title("amplitude spectrum of the error" + (f" from sample {start}" if start else ""), fontsize=9)
    spectrum.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
