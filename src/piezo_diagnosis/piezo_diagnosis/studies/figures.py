# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The blind studies' figures: what was hidden against what was named, and how that depends
on the effect's size (``fig_study.png`` beside each study's summary.md).
"""
from __future__ import annotations

import pathlib

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Effect-size bins (multiples of the noise rms) for the names-right rate.
SIZE_BINS = (0.5, 1.0, 2.0, 3.0, 6.0, 12.0)


def _short(name: str) -> str:
    return name.replace("_", " ").replace("rate dependent hysteresis", "rate-dep. hyst.") \
        .replace("amplifier bandwidth", "amp. bandwidth").replace("actuator dynamics", "actuator dyn.")


def _rate_by_size(ax, sizes: np.ndarray, right: np.ndarray, second: np.ndarray | None = None,
                  second_label: str = "") -> None:
    """Bars: fraction named right per size bin (stacked on it, the fraction ``second`` counts:
    a tie or a possible effect), with the counts named right.
    """
    edges = np.asarray(SIZE_BINS)
    labels = [f"{a:g}-{b:g}" for a, b in zip(edges[:-1], edges[1:])]
    idx = np.clip(np.digitize(sizes, edges) - 1, 0, len(labels) - 1)
    pos = np.arange(len(labels))
    n = np.bincount(idx, minlength=len(labels))
    r = np.bincount(idx, weights=right.astype(float), minlength=len(labels))
    frac = np.divide(r, n, out=np.zeros(len(labels)), where=n > 0)
    ax.bar(pos, frac, color="tab:green", label="named right")
    if second is not None:
        q = np.bincount(idx, weights=second.astype(float), minlength=len(labels))
        ax.bar(pos, np.divide(q, n, out=np.zeros(len(labels)), where=n > 0), bottom=frac, color="tab:orange",
               alpha=0.7, label=second_label)
    for p, k, f in zip(pos, n, frac):
        ax.text(p, 1.02, f"{int(r[p])}/{k}", ha="center", va="bottom", fontsize=8)
    ax.axvline(pos[edges[:-1] >= 3.0][0] - 0.5, color="0.5", ls=":", lw=1)
    ax.set_xticks(pos, labels)
    ax.set_ylim(0, 1.4)
    ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
    ax.set_xlabel("effect size (× noise rms); right of the dotted line: ≥ 3 ×")
    ax.set_ylabel("fraction of cases (named right / cases above the bars)")
    ax.legend(loc="upper left", fontsize=8, frameon=False, ncol=2)


def blind_figure(summary: dict, results: list[dict], path: pathlib.Path, title: str) -> None:
    """Confusion matrix (single-effect and no-effect cases) and names right by effect size."""
    confusion = summary["confusion"]
    hidden = list(confusion)
    named = list(next(iter(confusion.values())))
    m = np.array([[confusion[h][n] for n in named] for h in hidden], dtype=float)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.25, 1]})
    rows = m.sum(axis=1, keepdims=True)
    ax.imshow(np.divide(m, rows, out=np.zeros_like(m), where=rows > 0), cmap="Greens", vmin=0, vmax=1)
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            if m[i, j]:
                ax.text(j, i, f"{int(m[i, j])}", ha="center", va="center", fontsize=9,
                        color="white" if m[i, j] > 0.6 * rows[i, 0] else "black")
    ax.set_xticks(range(len(named)), [_short(n) for n in named], rotation=50, ha="right", fontsize=8)
    ax.set_yticks(range(len(hidden)), [_short(h) for h in hidden], fontsize=8)
    ax.set_xlabel("named")
    ax.set_ylabel("hidden")
    ax.set_title("confusion (one effect or none per case)", fontsize=10)
    single = [r for r in results if len(r["hidden"]) == 1]
    sizes = np.array([r["min_ratio"] for r in single], dtype=float)
    right = np.array([r["names_right"] for r in single], dtype=bool)      # (a study of none cases: empty)
    _rate_by_size(bx, sizes, right, np.array([r["named_or_equivalent"] for r in single], dtype=bool) & ~right,
                  "equivalent to the named (a tie)")
    bx.set_title(f"names right by size; false alarms {summary['false_alarms']}/{summary['none_cases']}",
                 fontsize=10)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def blind_real_figure(summary: dict, path: pathlib.Path, title: str) -> None:
    """Every concealed case at its size: named right (with its key parameter within the study's
    tolerance or not), possible or equivalent with the parameter right, or missed; a red ring
    marks a false alarm. Beside it, the rates by size.
    """
    rows = summary["rows"]
    effects = sorted({r["effect"] for r in rows}, key=[r["effect"] for r in rows].index)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.3, 1]})
    styles = {"named right": dict(marker="o", color="tab:green"),
              "named right, parameter off > 20 %": dict(marker="D", color="tab:olive"),
              "possible, parameter right": dict(marker="o", color="tab:orange", fillstyle="none", mew=2),
              "equivalent to the named": dict(marker="s", color="tab:orange", fillstyle="none", mew=2),
              "missed": dict(marker="x", color="0.4")}
    shown = set()
    for r in rows:
        kind = ("named right" if r["named_right"] and r["param_ok"] else
                "named right, parameter off > 20 %" if r["named_right"] else
                "possible, parameter right" if r["named_possible"] else
                "equivalent to the named" if r["named_equivalent"] else "missed")
        y = effects.index(r["effect"])
        ax.plot(r["ratio"], y, ls="none", ms=9, label=None if kind in shown else kind, **styles[kind])
        shown.add(kind)
        if r["false_alarm"]:
            ax.plot(r["ratio"], y, ls="none", marker="o", ms=15, fillstyle="none", color="tab:red", mew=1.5,
                    label=None if "fa" in shown else "false alarm: " + "another effect named")
            shown.add("fa")
    ax.set_xscale("log")
    ax.set_xticks([0.5, 1, 2, 3, 5, 10], ["0.5", "1", "2", "3", "5", "10"])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.axvline(3.0, color="0.5", ls=":", lw=1)
    ax.set_yticks(range(len(effects)), [_short(e) for e in effects])
    ax.set_ylim(-0.6, len(effects) - 0.4)
    ax.set_xlabel("concealed effect size (× noise rms)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, frameon=False, ncol=3)
    ax.set_title(f"named right {summary['names_right']}/{summary['cases']}, false alarms "
                 f"{summary['false_alarms']}/{summary['cases']}", fontsize=10)
    _rate_by_size(bx, np.array([r["ratio"] for r in rows]), np.array([r["named_right"] for r in rows]),
                  np.array([r["named_possible"] or r["named_equivalent"] for r in rows]),
                  "possible or equivalent, parameter right")
    bx.set_title("by size", fontsize=10)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
