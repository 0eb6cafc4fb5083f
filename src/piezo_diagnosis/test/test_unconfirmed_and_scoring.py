# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis' decisions on given trial outcomes (ROS-free, no fit), through the functions of
its parts: which of the passing candidates is named and which are equivalent
(``selection.choose``), what a creep and a resonance need to be confirmed (``judge.phase_evidence``), the
"possible, not confirmed" tier (``review.unconfirmed``), a joint re-fit at a bound
(``selection.refit_jointly``); and the semi-real study's scorer.
"""
import numpy as np

from piezo_diagnosis import localise, selection
from piezo_diagnosis.candidates import Context, by_name
from piezo_diagnosis.config import DiagnosisConfig
from piezo_diagnosis.judge import Evidence, Trial, phase_evidence
from piezo_diagnosis.nominal.protocol import Identified
from piezo_diagnosis.review import unconfirmed
from piezo_diagnosis.selection import Effect, Selection, choose, refit_jointly
from piezo_diagnosis.signals import Signals
from piezo_diagnosis.state import RecordingState, Split
from piezo_diagnosis.studies.blind_real import conceal, make_cases, score, strength_for_ratio

CONFIG = DiagnosisConfig()


def _state(y, x, noise=0.01, sample_time=1e-3) -> RecordingState:
    """A recording judged on its second half, with its drive phases; no nominal fitted (these
    decisions read only the recording, the split, the noise floor, the trials, and that the
    nominal carries no noise of its own: ``protocol.Identified``'s answer).
    """
    n = y.shape[0]
    signals = Signals(np.arange(n) * sample_time, x, y, sample_time)
    context = Context(sample_time=sample_time, duration=n * sample_time, max_rate=1.0, y_span=2.0,
                      y_min=-1.0, y_max=1.0)
    empty = np.zeros(0)
    return RecordingState(signals, Split(n, n // 2), noise, Identified(), empty, empty, None, np.zeros(n), 0.0,
                          localise.drive_phases(x, sample_time), context)


def _trial(name, values, train_score, delta_bic, heldout_score, reason="held-out NRMSE falls by only ...",
           at_bound=""):
    return Trial(by_name(name), values, prediction=np.zeros(3), reason=reason, at_bound=at_bound,
                 evidence=Evidence(1.0, 1.0 - heldout_score, delta_bic=delta_bic), train_score=train_score)


def _selection(trials, accepted=()):
    state = _state(np.zeros(10), np.zeros(10))
    return Selection(state, [Effect(tr, tr.values, dict(tr.values)) for tr in accepted],
                     {tr.name: tr for tr in trials})


def test_training_support_without_held_out_verdict_is_possible_strongest_first():
    trials = [_trial("time_delay", {"delay_s": 0.003}, 0.30, -8000.0, 0.002),
              _trial("amplifier_bandwidth", {"cutoff_hz": 70.0}, 0.10, -2500.0, -0.004)]
    found = unconfirmed(_selection(trials), CONFIG)
    assert [u["name"] for u in found] == ["time_delay", "amplifier_bandwidth"]
    assert found[0]["params"] == {"delay_s": 0.003} and found[0]["train_nrmse_fall"] == 0.30


def test_refuted_weak_accepted_or_unphysical_candidates_are_not_possible():
    refuted = _trial("time_delay", {"delay_s": 0.003}, 0.30, -8000.0, -0.05)       # held-out clearly worse
    confirmed = _trial("amplifier_bandwidth", {"cutoff_hz": 70.0}, 0.30, -8000.0, 0.05)  # held-out clearly better
    weak = _trial("output_drift", {"drift_per_s": 0.01}, 0.002, -50.0, 0.0)       # training barely moves
    no_bic = _trial("long_creep", {"time_constant_s": 1.0, "gain": 0.01}, 0.05, -5.0, 0.0)
    at_bound = _trial("slew_rate_limit", {"slew_v_per_s": 10.0}, 0.3, -900.0, 0.0,
                      reason="not physical: slew_v_per_s at its bound", at_bound="slew_v_per_s at its bound")
    no_fit = Trial(by_name("saturation"), reason="fit failed from every start")      # no prediction
    taken = _trial("actuator_dynamics", {"resonance_hz": 50.0, "damping_ratio": 0.3}, 0.3, -900.0, 0.0)
    trials = [refuted, confirmed, weak, no_bic, at_bound, no_fit, taken]
    assert unconfirmed(_selection(trials, accepted=[taken]), CONFIG) == []


def _row(index, effect, params, named=(), found=None, unconfirmed=None):
    unconfirmed = unconfirmed or {}
    return {"index": index, "effect": effect, "params": params, "ratio": 4.0, "sample_time": 1e-3, "motion_max": 10.0,
            "named": list(named), "found": found or {}, "unconfirmed": list(unconfirmed),
            "unconfirmed_params": unconfirmed, "equivalent_params": {}, "verdict": "", "nrmse_final": 0.01,
            "nrmse_plain": 0.02}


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


def test_semi_real_saturation_clips_the_motion_and_keeps_the_sensor_noise(tmp_path):
    # The sensor reads the clipped motion plus its own noise: the clipped stretch stays noisy,
    # and the depth is scored below the largest motion.
    t = np.arange(4000) * 1e-3
    x = 10.0 * np.sin(2 * np.pi * t)
    noise = 0.01 * np.random.default_rng(0).standard_normal(t.size)
    csv = tmp_path / "rec.csv"
    np.savetxt(csv, np.column_stack([t, x, x + noise]), delimiter=",", header="t,x,y", comments="")
    cases = make_cases(csv, 5, seed=0, only={4})
    clipped = next(c for c in cases if c["effect"] == "saturation")
    level = clipped["params"]["level"]
    change = clipped["y"] - cases[0]["y"]
    assert np.all(change <= 1e-12) and np.any(change < 0)
    top = change < -1e-9                          # where the motion was above the level
    assert np.std(clipped["y"][top]) > 0.5 * 0.01   # still noisy there
    depth = clipped["motion_max"] - level
    assert 0 < depth < 0.3 * 20
    row = {**_row(1, "saturation", {"level": level}, named=["saturation"],
                  found={"saturation": {"level": level - 0.1 * depth}}), "motion_max": clipped["motion_max"]}
    row = score([_row(0, None, {}), row])["rows"][0]
    assert row["named_right"] and row["param_ok"] and abs(row["param_error"] - 0.1) < 1e-9


def _passing(state, name, values, prediction, delta_bic):
    return Trial(by_name(name), values, prediction=prediction, passed=True,
                 evidence=Evidence(1.0, state.holdout_nrmse(prediction), delta_bic=delta_bic))


def test_a_held_out_tie_names_the_candidate_with_fewer_parameters():
    # A resonance 0.2 % better held out than a delay -- "significant" against the sensor noise
    # over many samples, but below the 1 % an effect must gain -- is a tie; the delay's one
    # parameter beats the resonance's two, though the resonance's training BIC is lower.
    rng = np.random.default_rng(0)
    t = np.arange(20000) * 1e-3
    x = np.sin(2 * np.pi * t)
    truth = x + 0.01 * rng.standard_normal(t.size)
    state = _state(truth, x)
    structure = 0.05 * np.sin(2 * np.pi * 7 * t)                       # what no candidate explains
    resonance = _passing(state, "actuator_dynamics", {"resonance_hz": 50.0, "damping_ratio": 0.5},
                         truth + structure * 0.998, -330.0)
    delay = _passing(state, "time_delay", {"delay_s": 0.002}, truth + structure, -320.0)
    low_pass = _passing(state, "amplifier_bandwidth", {"cutoff_hz": 20.0}, truth + 1.5 * structure, -250.0)
    assert resonance.score > delay.score > low_pass.score
    best, equivalent = choose(state, [resonance, delay, low_pass], CONFIG)
    assert best.name == "time_delay" and equivalent == [resonance]
    assert "fewest parameters" in best.chosen_by and "actuator_dynamics" in best.chosen_by
    # A clear held-out winner is named whatever its parameter count.
    clear = _passing(state, "actuator_dynamics", {"resonance_hz": 50.0, "damping_ratio": 0.5}, truth, -330.0)
    best, equivalent = choose(state, [clear, delay], CONFIG)
    assert best.name == "actuator_dynamics" and equivalent == [] and best.chosen_by == "held-out error"


def test_a_creep_needs_held_out_dwells_to_be_confirmed():
    rng = np.random.default_rng(1)
    t = np.arange(20000) * 1e-3
    creep = by_name("long_creep")
    values = {"time_constant_s": 0.5, "gain": 0.02}
    # A steady sine never rests: the held-out part cannot show creep.
    sine = np.sin(2 * np.pi * t)
    state = _state(sine + 0.01 * rng.standard_normal(t.size), sine)
    why = phase_evidence(state, creep, values, np.zeros(t.size), sine, CONFIG)
    assert "0 s of them" in why and "lag" in why
    # Moves and dwells: an improvement in the dwells confirms it, one only in the moves does not.
    x = np.repeat(rng.uniform(-1, 1, 20), 1000)
    x = np.convolve(x, np.ones(100) / 100, mode="same")                 # 0.1 s moves, 0.9 s dwells
    y = x + 0.01 * rng.standard_normal(t.size)
    state = _state(y, x)
    before = x + 0.05 * (state.phases == "dwell") + 0.05 * (state.phases == "move")
    assert phase_evidence(state, creep, values, before, x, CONFIG) == ""
    moves_only = x + 0.05 * (state.phases == "dwell")
    assert "not in the dwells" in phase_evidence(state, creep, values, before, moves_only, CONFIG)
    # Other candidates need no particular phase.
    assert phase_evidence(state, by_name("time_delay"), {"delay_s": 0.002}, before, x, CONFIG) == ""


def test_a_resonance_needs_its_improvement_near_its_frequency():
    """A 60 Hz mode ringing after moves is confirmed where it rings; one that only lags a 1 Hz
    sine (its improvement all at 1 Hz, far below its band) is not, however large the improvement.
    """
    rng = np.random.default_rng(2)
    t = np.arange(20000) * 1e-3
    resonance = by_name("actuator_dynamics")
    values = {"resonance_hz": 60.0, "damping_ratio": 0.05}
    sine = np.sin(2 * np.pi * t)
    lagged = np.sin(2 * np.pi * (t - 0.004))
    state = _state(lagged + 0.01 * rng.standard_normal(t.size), sine)
    why = phase_evidence(state, resonance, values, sine, lagged, CONFIG)
    assert "not between 46.2 and 78 Hz" in why and "lag" in why
    ringing = np.zeros(t.size)
    for start in range(0, t.size, 2000):                                 # a decaying 60 Hz ring every 2 s
        s = np.arange(t.size - start) * 1e-3
        ringing[start:] += 0.05 * np.exp(-2 * np.pi * 60 * 0.05 * s) * np.sin(2 * np.pi * 60 * s)
    state = _state(sine + ringing + 0.01 * rng.standard_normal(t.size), sine)
    assert phase_evidence(state, resonance, values, sine, sine + ringing, CONFIG) == ""


def test_a_joint_refit_that_pushes_a_parameter_to_its_bound_keeps_the_rounds_values(monkeypatch):
    first = _trial("actuator_dynamics", {"resonance_hz": 79.3, "damping_ratio": 0.38}, 0.3, -400.0, 0.27)
    second = _trial("long_creep", {"time_constant_s": 1.5, "gain": 0.037}, 0.3, -400.0, 0.4)
    effects = [Effect(first, first.values, dict(first.values)), Effect(second, second.values, dict(second.values))]
    pushed = {"actuator_dynamics": {"resonance_hz": 90.0, "damping_ratio": 0.64},
              "long_creep": {"time_constant_s": 1.47, "gain": 0.038}}
    monkeypatch.setattr(selection, "fit_jointly", lambda *a, **k: (
        pushed, 5.0, "actuator_dynamics resonance_hz = 90 is at its bound [2, 90]"))
    state = _state(np.zeros(10), np.zeros(10))
    refitted, after = refit_jointly(state, effects, CONFIG, progress=lambda msg: None)
    assert after is state and [e.values for e in refitted] == [first.values, second.values]
    assert refitted[0].params == {"resonance_hz": 79.3, "damping_ratio": 0.38}


def test_a_concealed_resonance_is_sized_above_a_tenth_of_the_sample_rate_when_small():
    """At 200 Hz the resonance search ended at 0.1 / T_s = 20 Hz, so every small resonance
    was made at 20 Hz and larger than drawn; it now reaches 0.4 / T_s.
    """
    ts = 5e-3
    t = np.arange(4000) * ts
    x = 1.8 - 1.8 * np.cos(2 * np.pi * t)
    motion = 10.0 * x
    y = motion + 0.02 * np.random.default_rng(0).standard_normal(t.size)
    _, y40, _ = conceal("actuator_dynamics", t, x, y, 40.0, ts, 1.0, motion)
    target = float(np.sqrt(np.mean((y40 - y) ** 2)))                # the change a 40 Hz resonance makes
    fr, size = strength_for_ratio("actuator_dynamics", target, t, x, y, ts, 1.0, recorded=motion)
    assert 38.0 < fr < 42.0
    assert abs(size / target - 1.0) < 0.05
