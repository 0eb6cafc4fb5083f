# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The figures' min-max decimation keeps what a line plot shows; the blind studies' figures."""
import numpy as np

from piezo_diagnosis.studies import blind
from piezo_diagnosis.studies.blind_real import score
from piezo_diagnosis.studies.figures import blind_figure, blind_real_figure
from piezo_diagnosis.plotting import envelope


def test_envelope_keeps_each_bins_extremes_in_time_order():
    rng = np.random.default_rng(4)
    t = np.arange(100_003) * 1e-3
    v = np.cumsum(rng.normal(size=t.size))
    v[777] = 1e3                                   # a spike the figure must show
    te, ve = envelope(t, v, columns=500)
    width = -(-t.size // 500)
    bins = -(-t.size // width)
    assert te.size == 2 * bins <= 1000 and np.all(np.diff(te) >= 0)
    assert ve.max() == v.max() and ve.min() == v.min() and 1e3 in ve
    for b in (0, 123, bins - 1):                   # each bin's min and max, nothing else
        part = v[b * width:(b + 1) * width]
        assert part.size and sorted(ve[2 * b:2 * b + 2]) == [part.min(), part.max()]


def test_short_lines_are_left_alone():
    t = np.arange(50.0)
    te, ve = envelope(t, t ** 2, columns=20)
    assert te is t or np.array_equal(te, t)
    np.testing.assert_array_equal(ve, t ** 2)


def _blind_result(index, hidden, named, ratio, equivalent=()):
    report = {"effects": [{"name": n, "params": {blind.KEY_PARAM[n]: 1e-3}, "nrmse_before": 1.0, "nrmse_after": 0.5,
                           "equivalent": [{"name": q} for q in equivalent]} for n in named],
              "nominal": {"nrmse_holdout": 1.0}, "final": {"nrmse_holdout": 0.5}}
    truth = {"index": index, "category": hidden[0] if hidden else "none", "effects": list(hidden),
             "ratio_to_noise": {h: ratio for h in hidden}, "params": {h: {blind.KEY_PARAM[h]: 1e-3} for h in hidden}}
    return {**blind.score(truth, report), "truth": truth, "elapsed_s": 1.0}


def test_blind_study_figures_are_written(tmp_path):
    results = [_blind_result(0, ["time_delay"], ["time_delay"], 4.0),
               _blind_result(1, ["actuator_dynamics"], ["time_delay"], 1.5, equivalent=["actuator_dynamics"]),
               _blind_result(2, [], [], None), _blind_result(3, ["saturation"], [], 0.7)]
    assert results[1]["named_or_equivalent"] and not results[1]["names_right"]
    summary = blind.summarise(results)
    assert (summary["named_or_equivalent_all"], summary["names_right_all"]) == (2, 1)
    blind_figure(summary, results, tmp_path / "own.png", "test")
    rows = [{"index": 0, "effect": None, "params": {}, "ratio": 0.0, "sample_time": 1e-3, "named": [], "found": {},
             "unconfirmed": [], "unconfirmed_params": {}, "equivalent_params": {}, "verdict": "", "nrmse_final": 0.01,
             "nrmse_plain": 0.02}]
    rows += [{**rows[0], "index": i, "effect": e, "params": {"delay_s": 0.003}, "ratio": r, "named": n,
              "found": {k: {"delay_s": 0.003} for k in n}} for i, (e, r, n) in
             enumerate([("time_delay", 4.0, ["time_delay"]), ("time_delay", 0.6, []),
                        ("time_delay", 8.0, ["long_creep"])], 1)]
    blind_real_figure(score(rows), tmp_path / "real.png", "test")
    for name in ("own.png", "real.png"):
        assert (tmp_path / name).stat().st_size > 20_000
