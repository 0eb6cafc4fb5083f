# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The "possible, not confirmed" tier of the diagnosis and the semi-real study's scorer (ROS-free,
no fit: the decisions on given trial outcomes).
"""
import numpy as np

from piezo_analysis.diagnosis.blind_real import make_cases, score
from piezo_analysis.diagnosis.candidates import BY_NAME
from piezo_analysis.diagnosis.core import Diagnosis, Trial


def _trial(name, values, train_score, delta_bic, heldout_score, reason="held-out NRMSE falls by only ...",
           at_bound=""):
    tr = Trial(BY_NAME[name], values, prediction=np.zeros(3), delta_bic=delta_bic, reason=reason, at_bound=at_bound)
    tr.train_score = train_score
    tr.nrmse_before, tr.nrmse_after = 1.0, 1.0 - heldout_score
    return tr


def _diagnosis(trials, accepted=()):
    d = Diagnosis()
    d.trials_ = {tr.candidate.name: tr for tr in trials}
    d.accepted_ = list(accepted)
    return d


def test_training_support_without_held_out_verdict_is_possible_strongest_first():
    trials = [_trial("time_delay", {"delay_s": 0.003}, 0.30, -8000.0, 0.002),
              _trial("amplifier_bandwidth", {"cutoff_hz": 70.0}, 0.10, -2500.0, -0.004)]
    found = _diagnosis(trials)._unconfirmed()
    assert [u["name"] for u in found] == ["time_delay", "amplifier_bandwidth"]
    assert found[0]["params"] == {"delay_s": 0.003} and found[0]["train_nrmse_fall"] == 0.30


def test_refuted_weak_accepted_or_unphysical_candidates_are_not_possible():
    refuted = _trial("time_delay", {"delay_s": 0.003}, 0.30, -8000.0, -0.05)       # held-out clearly worse
    confirmed = _trial("amplifier_bandwidth", {"cutoff_hz": 70.0}, 0.30, -8000.0, 0.05)  # held-out clearly better
    weak = _trial("output_drift", {"drift_per_s": 0.01}, 0.002, -50.0, 0.0)       # training barely moves
    no_bic = _trial("long_creep", {"time_constant_s": 1.0, "gain": 0.01}, 0.05, -5.0, 0.0)
    at_bound = _trial("slew_rate_limit", {"slew_v_per_s": 10.0}, 0.3, -900.0, 0.0,
                      reason="not physical: slew_v_per_s at its bound", at_bound="slew_v_per_s at its bound")
    no_fit = Trial(BY_NAME["saturation"], reason="fit failed from every start")      # no prediction
    taken = _trial("actuator_dynamics", {"resonance_hz": 50.0, "damping_ratio": 0.3}, 0.3, -900.0, 0.0)
    d = _diagnosis([refuted, confirmed, weak, no_bic, at_bound, no_fit, taken], accepted=[taken])
    assert d._unconfirmed() == []


def _row(index, effect, params, named=(), found=None, unconfirmed=None):
    unconfirmed = unconfirmed or {}
    return {"index": index, "effect": effect, "params": params, "ratio": 4.0, "sample_time": 1e-3, "y_max": 10.0,
            "named": list(named), "found": found or {}, "unconfirmed": list(unconfirmed),
            "unconfirmed_params": unconfirmed, "verdict": "", "nrmse_final": 0.01, "nrmse_plain": 0.02}


def test_semi_real_scorer_measures_on_top_of_the_recordings_own_lag():
    own_lag = {"time_delay": {"delay_s": 0.002}}
    results = [
        _row(0, None, {}, unconfirmed=own_lag),
        # named, 3 samples injected on the own 2: found 5 samples in all
        _row(1, "time_delay", {"delay_s": 0.003}, named=["time_delay"], found={"time_delay": {"delay_s": 0.005}}),
        # only possible, but with the right value on top of the own lag
        _row(2, "time_delay", {"delay_s": 0.004}, unconfirmed={"time_delay": {"delay_s": 0.0061}}),
        # a drift concealed, the own lag named with its own value: not a false alarm
        _row(3, "output_drift", {"drift_per_s": 0.01}, named=["output_drift", "time_delay"],
             found={"output_drift": {"drift_per_s": 0.0105}, "time_delay": {"delay_s": 0.0021}}),
        # a drift concealed, a delay named far from the own lag: the drift misnamed, a false alarm
        _row(4, "output_drift", {"drift_per_s": 0.01}, named=["time_delay"], found={"time_delay": {"delay_s": 0.009}}),
    ]
    s = score(results)
    rows = {r["index"]: r for r in s["rows"]}
    assert rows[1]["named_right"] and rows[1]["param_ok"]
    assert not rows[2]["named_right"] and rows[2]["named_possible"] and rows[2]["param_ok"]
    assert rows[3]["named_right"] and not rows[3]["false_alarm"]
    assert not rows[4]["named_right"] and rows[4]["false_alarm"]
    assert (s["names_right"], s["named_possible"], s["false_alarms"]) == (2, 1, 1)


def test_semi_real_scorer_takes_any_candidate_as_an_extra_effect():
    results = [_row(0, None, {}, unconfirmed={"rate_dependent_hysteresis": {"rate_gain_s_per_v": 1e-5}}),
               _row(1, "saturation", {"level": 9.0}, named=["rate_dependent_hysteresis", "long_creep"],
                    found={"rate_dependent_hysteresis": {"rate_gain_s_per_v": 1e-3},
                           "long_creep": {"time_constant_s": 0.5, "gain": 0.02}})]
    row = score(results)["rows"][0]
    assert row["extra"] == ["rate_dependent_hysteresis", "long_creep"] and row["false_alarm"]


def test_semi_real_saturation_depth_is_measured_below_the_untouched_maximum(tmp_path):
    # A clipped copy's own maximum is its clipping level: the depth must come from the untouched one.
    t = np.arange(4000) * 1e-3
    x = 10.0 * np.sin(2 * np.pi * t)
    y = x + 0.01 * np.random.default_rng(0).standard_normal(t.size)
    csv = tmp_path / "rec.csv"
    np.savetxt(csv, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="")
    cases = make_cases(csv, 5, seed=0, only={4})
    clipped = next(c for c in cases if c["effect"] == "saturation")
    assert clipped["y_max"] == cases[0]["y_max"] == np.max(y) > np.max(clipped["y"])
    level = clipped["params"]["level"]
    depth = clipped["y_max"] - level
    found = {"saturation": {"level": level - 0.1 * depth}}           # 10 % deeper
    row = score([_row(0, None, {}), {**_row(1, "saturation", {"level": level}, named=["saturation"], found=found),
                                     "y_max": clipped["y_max"]}])["rows"][0]
    assert row["named_right"] and row["param_ok"] and abs(row["param_error"] - 0.1) < 1e-9
