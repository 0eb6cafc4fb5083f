# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The blind study with a second experiment (issue 28): the designed drive run after a tie.

    blind_multi --cases 72 --out DIR [--seed 0] [--simulator other] [--jobs 2 | --scheduler ADDRESS]

Every case of the blind study (:mod:`.blind`, the same generator and scorer) is diagnosed
from its one recording first. Where that report leaves candidates tied (equivalents, or
effects possible but not confirmed), it writes ``next_experiment.csv``; that drive is then
run on the same hidden stage and the same simulation (the generator's ``simulate``: fresh
noise, nothing else changed), and the case is diagnosed again from both recordings together
(:func:`~piezo_diagnosis.api.diagnose_jointly`). Cases without a tie keep their single
report. The diagnosis sees only the CSV files, as in the single study.

Writes DIR/results.json, DIR/summary.md and DIR/fig_multi.png: names right, false alarms
and the key parameter, single recording against the two together, over all cases and over
the tie cases alone.
"""
from __future__ import annotations

import json
import pathlib
import sys

import numpy as np

from .. import scale_out
from ..api import diagnose, diagnose_jointly
from .blind import MISMATCH, case_key, make_case, study_arguments, write_case
from .blind_scores import score


def scored_joint(joint: dict) -> dict:
    """A joint report in the shape :func:`.blind_scores.score` reads (the first recording's
    held-out figures; an effect's held-out fall is its pooled one).
    """
    first = joint["recordings"][0]
    return {"effects": [{"name": e["name"], "params": e["params"],
                         "equivalent": [{"name": q} for q in e.get("equivalent", [])],
                         "nrmse_before": 1.0, "nrmse_after": 1.0 - e["joint_score"]} for e in joint["effects"]],
            "nominal": {"nrmse_holdout": first["nrmse_holdout_nominal"]},
            "final": {"nrmse_holdout": first["nrmse_holdout_final"]}}


def run_case(args) -> dict:
    """One case: its single diagnosis and, after a tie, the joint one with the designed drive."""
    index, seed, out, duration, simulator, mismatch = args
    category, k = case_key(index)
    directory = out / f"case_{index:03d}_{category}_{k}"
    try:
        case = make_case(category, k, seed, duration, simulator, mismatch, index=index)
    except RuntimeError as exc:
        return {"index": index, "generator_failed": str(exc)}
    real, sim = write_case(case, directory / "input")
    truth = case["truth"]
    single = diagnose(real, sim, axis="x", out=directory / "report", figures=False).to_dict()
    result = {"index": index, "truth": truth, "single": score(truth, single), "designed": False,
              "elapsed_s": single["elapsed_s"]}
    result["multi"] = result["single"]
    designed = directory / "report" / "next_experiment.csv"
    if designed.is_file():
        drive = np.loadtxt(designed, delimiter=",", skiprows=1)[:, 1]
        real2, sim2 = write_case(case["simulate"](drive), directory / "input_next")
        joint = diagnose_jointly([real, real2], [sim, sim2], axis="x", out=directory / "joint").to_dict()
        result.update(designed=True, tied=single.get("next_experiment", {}).get("tied", []),
                      multi=score(truth, scored_joint(joint)), elapsed_s=result["elapsed_s"] + joint["seconds"])
    return result


def _counts(rows: list[dict], which: str) -> dict:
    hidden = [r for r in rows if r["truth"]["effects"]]
    judged = [r for r in hidden if min(r["truth"]["ratio_to_noise"].values()) >= 3.0]
    none = [r for r in rows if not r["truth"]["effects"]]
    right = [r for r in hidden if r[which]["names_right"]]
    return {"cases": len(rows), "with_effect": len(hidden), "names_right": len(right),
            "named_or_equivalent": sum(r[which]["named_or_equivalent"] for r in hidden),
            "judged_ratio_ge_3": len(judged), "names_right_ge_3": sum(r[which]["names_right"] for r in judged),
            "params_right": sum(r[which]["params_right"] for r in right),
            "none_cases": len(none), "false_alarms": sum(r[which]["false_alarm"] for r in none)}


def summarise(results: list[dict]) -> dict:
    """Single against multi, over all cases and over those the first report left tied."""
    tie = [r for r in results if r["designed"]]
    return {"all": {w: _counts(results, w) for w in ("single", "multi")},
            "tie_cases": {w: _counts(tie, w) for w in ("single", "multi")},
            "designed": len(tie), "max_elapsed_s": max((r["elapsed_s"] for r in results), default=0.0)}


def summary_markdown(summary: dict, results: list[dict]) -> str:
    lines = ["| cases | | names right (effect hidden) | ≥ 3 × noise | named or equivalent | key parameter right, "
             "of those named | false alarms (no effect) |", "|---|---|---|---|---|---|---|"]
    for part, label in (("all", "all"), ("tie_cases", f"the {summary['designed']} the first report left tied")):
        for which, name in (("single", "one recording"), ("multi", "with the designed experiment")):
            c = summary[part][which]
            lines.append(f"| {label} | {name} | {c['names_right']}/{c['with_effect']} | "
                         f"{c['names_right_ge_3']}/{c['judged_ratio_ge_3']} | {c['named_or_equivalent']}/"
                         f"{c['with_effect']} | {c['params_right']}/{c['names_right']} | "
                         f"{c['false_alarms']}/{c['none_cases']} |")
    lines += ["", "| case | hidden | size (x noise) | tied after one recording | named from one | "
              "named from both |", "|---|---|---|---|---|---|"]
    for r in results:
        if not r["designed"]:
            continue
        truth = r["truth"]
        size = ", ".join(f"{v:.1f}" for v in truth["ratio_to_noise"].values()) or "-"
        tied = "; ".join(" / ".join(p for p in pair if p) for pair in r.get("tied", [])) or "-"
        lines.append(f"| {r['index']} | {', '.join(truth['effects']) or 'none'} | {size} | {tied} | "
                     f"{', '.join(r['single']['named']) or 'none'} | {', '.join(r['multi']['named']) or 'none'} |")
    return "\n".join(lines) + "\n"


def figure(summary: dict, path: pathlib.Path, title: str) -> pathlib.Path:
    """Names right and false alarms: one recording against two, all cases and the tie cases."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4))
    groups = [("all", "all cases"), ("tie_cases", "cases tied after one recording")]
    for g, (part, label) in enumerate(groups):
        for k, (which, name, colour) in enumerate((("single", "one recording", "tab:orange"),
                                                  ("multi", "with the designed experiment", "tab:blue"))):
            c = summary[part][which]
            frac = c["names_right"] / c["with_effect"] if c["with_effect"] else 0.0
            bar = ax.bar(3 * g + k, frac, color=colour, label=name if g == 0 else None)
            ax.bar_label(bar, [f"{c['names_right']}/{c['with_effect']}\n{c['false_alarms']} false alarms"],
                         fontsize=8)
    ax.set_xticks([0.5, 3.5], [label for _, label in groups])
    ax.set_ylim(0, 1.25)
    ax.set_ylabel("names right (effect hidden)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_study(out: pathlib.Path, cases, seed: int = 0, duration: float = 30.0, jobs: int = 2, progress=True,
              simulator: str = "own", scheduler: str | None = None, mismatch: tuple[float, float] = MISMATCH) -> dict:
    """Generate, diagnose (once, and again with the designed experiment after a tie) and score."""
    out.mkdir(parents=True, exist_ok=True)
    work = [(i, seed, out, duration, simulator, tuple(mismatch)) for i in cases]
    results = scale_out.map_in_order(run_case, work, jobs, scheduler, desc="multi-experiment cases",
                                     progress=progress)
    failed = [r["generator_failed"] for r in results if "generator_failed" in r]
    results = [r for r in results if "generator_failed" not in r]
    summary = summarise(results)
    summary["generator_failed"] = failed
    (out / "results.json").write_text(json.dumps({"summary": summary, "cases": results}, indent=2, default=float)
                                      + "\n")
    (out / "summary.md").write_text(summary_markdown(summary, results))
    figure(summary, out / "fig_multi.png",
           f"multi-experiment study, {'another simulator' if simulator == 'other' else 'own stage family'}: "
           f"{len(results)} cases, seed {seed}")
    return summary


def main(argv=None) -> int:
    ap = study_arguments("blind_multi", __doc__.splitlines()[0])
    args = ap.parse_args(argv)
    scale_out.check_arguments(ap, args)
    run_study(args.out, range(args.first, args.first + args.cases), args.seed, args.duration, args.jobs,
              simulator=args.simulator, scheduler=args.scheduler, mismatch=args.mismatch)
    print((args.out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
