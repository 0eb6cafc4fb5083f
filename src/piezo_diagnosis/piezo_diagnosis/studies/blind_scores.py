# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Scoring the blind study (:mod:`.blind`): one report against its truth, the study's summary,
its acceptance criteria and tables.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis import physics

SAMPLE_TIME = 1e-3                  # the study's recordings [s]
#: The effects the generated studies hide, by name: the study's own list, so that its cases
#: keep their meaning when an effect is registered or the registry's order changes.
EFFECTS = ("time_delay", "amplifier_bandwidth", "actuator_dynamics", "rate_dependent_hysteresis", "slew_rate_limit",
           "output_drift", "long_creep", "saturation", "cross_coupling")


#: The parameter scored per effect: each candidate's own key.
KEY_PARAM = {name: physics.get(name).key for name in EFFECTS}


def parameter_ok(name: str, truth: float, found: float) -> tuple[bool, float]:
    """Key parameter right? Delays within one sample, everything else within 20 %."""
    if name == "time_delay":
        err = abs(found - truth)
        return err <= SAMPLE_TIME, err
    err = abs(found - truth) / abs(truth)
    return err <= 0.2, err


def score(truth: dict, report: dict) -> dict:
    """Compare one report.json with its truth.json."""
    named = [e["name"] for e in report["effects"]]
    hidden = truth["effects"]
    # The named effects and the candidates the report calls equivalent to them (the held-out
    # part cannot tell them apart): a tie reported as a tie.
    listed = set(named) | {q["name"] for e in report["effects"] for q in e.get("equivalent", [])}
    out = {"index": truth["index"], "category": truth["category"], "hidden": hidden, "named": named,
           "min_ratio": min(truth["ratio_to_noise"].values()) if hidden else None,
           "names_right": named == hidden if len(hidden) < 2 else set(named) == set(hidden),
           "order_right": named == hidden, "false_alarm": bool(named) and not hidden,
           "named_or_equivalent": bool(hidden) and set(hidden) <= listed,
           "heldout_never_rises": all(e["nrmse_after"] <= e["nrmse_before"] for e in report["effects"]),
           "nrmse_nominal": report["nominal"]["nrmse_holdout"], "nrmse_final": report["final"]["nrmse_holdout"],
           "params": {}}
    for e in report["effects"]:
        if e["name"] in hidden:
            key = KEY_PARAM[e["name"]]
            ok, err = parameter_ok(e["name"], truth["params"][e["name"]][key], e["params"][key])
            out["params"][e["name"]] = {"key": key, "truth": truth["params"][e["name"]][key],
                                        "found": e["params"][key], "error": err, "ok": ok}
    out["params_right"] = all(p["ok"] for p in out["params"].values()) and len(out["params"]) == len(hidden)
    return out


def summarise(results: list[dict]) -> dict:
    """Confusion matrix and the acceptance figures of the issue."""
    labels = list(EFFECTS) + ["none"]
    confusion = {h: {n: 0 for n in labels + ["other"]} for h in labels}
    for r in results:
        if len(r["hidden"]) > 1:
            continue
        h = r["hidden"][0] if r["hidden"] else "none"
        n = r["named"][0] if len(r["named"]) == 1 else ("none" if not r["named"] else "other")
        confusion[h][n] += 1
    judged = [r for r in results if r["hidden"] and r["min_ratio"] >= 3.0]
    none = [r for r in results if not r["hidden"]]
    mixtures = [r for r in results if len(r["hidden"]) > 1]
    return {
        "cases": len(results),
        "judged_ratio_ge_3": len(judged),
        "names_right_ge_3": sum(r["names_right"] for r in judged),
        "params_right_ge_3": sum(r["params_right"] for r in judged if r["names_right"]),
        "names_right_all": sum(r["names_right"] for r in results if r["hidden"]),
        "named_or_equivalent_ge_3": sum(r["named_or_equivalent"] for r in judged),
        "named_or_equivalent_all": sum(r["named_or_equivalent"] for r in results if r["hidden"]),
        "with_effect": sum(1 for r in results if r["hidden"]),
        "none_cases": len(none),
        "false_alarms": sum(r["false_alarm"] for r in none),
        "mixtures": len(mixtures),
        "mixtures_both_named": sum(r["names_right"] for r in mixtures),
        "mixtures_order_right": sum(r["order_right"] for r in mixtures),
        "heldout_never_rises": all(r["heldout_never_rises"] for r in results),
        "confusion": confusion,
        "max_elapsed_s": max(r["elapsed_s"] for r in results),
    }


def acceptance(summary: dict) -> list[str]:
    """The issue's acceptance criteria; returns the failures (empty: all met)."""
    fails = []
    j = summary["judged_ratio_ge_3"]
    if j and summary["names_right_ge_3"] < 0.9 * j:
        fails.append(f"names right {summary['names_right_ge_3']}/{j} < 90 % (ratio >= 3)")
    if summary["names_right_ge_3"] and summary["params_right_ge_3"] < 0.9 * summary["names_right_ge_3"]:
        fails.append(f"key parameter right {summary['params_right_ge_3']}/{summary['names_right_ge_3']} < 90 %")
    if summary["none_cases"] and summary["false_alarms"] > 0.05 * summary["none_cases"]:
        fails.append(f"false alarms {summary['false_alarms']}/{summary['none_cases']} > 5 %")
    if not summary["heldout_never_rises"]:
        fails.append("held-out NRMSE rose with an accepted effect")
    return fails


def summary_markdown(summary: dict, results: list[dict]) -> str:
    """The study tables (docs/diagnosis.md): acceptance, confusion matrix, parameter errors, held-out NRMSE."""
    s = summary
    pct = lambda a, b: f"{a}/{b} ({100 * a / b:.0f} %)" if b else "0/0"     # noqa: E731
    lines = ["| criterion | result |", "|---|---|",
             f"| names right, effect ≥ 3 × noise rms | {pct(s['names_right_ge_3'], s['judged_ratio_ge_3'])} |",
             f"| key parameter within 20 % (delay: 1 sample), of those | "
             f"{pct(s['params_right_ge_3'], s['names_right_ge_3'])} |",
             f"| names right, all cases with an effect (0.5-12 × noise) | "
             f"{pct(s['names_right_all'], s['with_effect'])} |",
             f"| hidden effects named or equivalent to the named (a tie reported as one), ≥ 3 × / all | "
             f"{pct(s['named_or_equivalent_ge_3'], s['judged_ratio_ge_3'])} / "
             f"{pct(s['named_or_equivalent_all'], s['with_effect'])} |",
             f"| false alarms (cases without effect) | {pct(s['false_alarms'], s['none_cases'])} |",
             f"| mixtures: both named / in the right order | {s['mixtures_both_named']}/{s['mixtures']} / "
             f"{s['mixtures_order_right']}/{s['mixtures']} |",
             f"| held-out NRMSE never rises with an accepted effect | {'yes' if s['heldout_never_rises'] else 'NO'} |",
             f"| slowest case (30 s at 1 kHz, one process) | {s['max_elapsed_s']:.0f} s |", ""]
    labels = list(EFFECTS) + ["none"]
    short = {n: n.replace("_", " ") for n in labels}
    lines += ["Confusion matrix (single-effect and no-effect cases; rows hidden, columns named; "
              "'other' = more than one named):", "",
              "| hidden \\ named | " + " | ".join(short[n] for n in labels) + " | other |",
              "|---|" + "---|" * (len(labels) + 1)]
    for h in labels:
        row = s["confusion"][h]
        lines.append(f"| {short[h]} | " + " | ".join(str(row[n]) if row[n] else "·" for n in labels + ["other"]) + " |")
    lines += ["", "Key parameter of every correctly named effect (truth → found, relative error; delays in "
                  "samples):", "",
              "| case | effect | ratio to noise | key | truth | found | error |", "|---|---|---|---|---|---|---|"]
    for r in results:
        for name, p in r["params"].items():
            ratio = r["truth"]["ratio_to_noise"][name]
            err = f"{p['error'] / SAMPLE_TIME:.2f} samples" if name == "time_delay" else f"{100 * p['error']:.1f} %"
            lines.append(f"| {r['index']} | {name} | {ratio:.1f} | {p['key']} | {p['truth']:.4g} | {p['found']:.4g} | "
                         f"{err}{'' if p['ok'] else ' ✗'} |")
    misses = [r for r in results if (r["hidden"] and not r["names_right"]) or r["false_alarm"]]
    lines += ["", "Every miss:", ""] + [
        f"- case {r['index']}: hidden {r['hidden'] or 'none'} (ratio "
        f"{', '.join(f'{v:.1f}' for v in r['truth']['ratio_to_noise'].values()) or '-'}), named {r['named'] or 'none'}"
        for r in misses] + ([] if misses else ["- none"])
    gains = [1 - r["nrmse_final"] / r["nrmse_nominal"] for r in results if r["named"]]
    if gains:
        lines += ["", f"Held-out NRMSE with the accepted effects vs the re-calibrated nominal model, over the "
                  f"{len(gains)} cases with an accepted effect: median {100 * float(np.median(gains)):.1f} % lower "
                  f"(min {100 * min(gains):.1f} %, max {100 * max(gains):.1f} %)."]
    return "\n".join(lines) + "\n"
