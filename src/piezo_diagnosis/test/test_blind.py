# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Subsets of the three blind studies (the full studies: `make blind`, `make blind-other`,
`make blind-real`; results in docs/diagnosis.md).

1. Own family (seed 1, cases 0-11): one case of each of the nine effects, two without
   effect, one mixture; the simulation is the project's stage a few per cent off. The old
   diagnosis, which only knew the stage family, met 90 % names right at >= 3x noise here;
   this one judges against the best of several nominal models (the simulation, a
   free-weight MPI, the stage re-calibrated) and confuses the lag-like effects (delay,
   amplifier bandwidth, actuator dynamics) more: the bars below are what it is held to,
   fixed when the method was, and the misses are in docs/diagnosis.md.
2. Another simulator (seed 2, four cases, for the time budget of make test): the simulation is a Bouc-Wen
   actuator fitted to the drive, far from the recording (9-51x the noise); an effect must still be named, and
   the case without effect must stay silent.
3. Semi-real: effects concealed in the shared real recording (skipped without it).
4. Multi-experiment (`make blind-multi`): one case whose first report is a tie, decided by the
   experiment the report designed.
5. Semi-real pairs (`make blind-pair`): the shared recording against a repeat-like copy of itself.
"""
import json
import os
import pathlib

import pytest

from piezo_diagnosis.studies.blind import run_study

SHARED = pathlib.Path(os.environ.get("PIEZO_SHARED_DIR", pathlib.Path(__file__).resolve().parents[3].parent / "shared"))
RECORDING = SHARED / "data" / "smarthysteresis_150V_1Hz" / "piezo_150V_1Hz.csv"


def _print(tmp_path):
    for r in json.loads((tmp_path / "results.json").read_text())["cases"]:
        print(f"case {r['index']:2d}: hidden {r['hidden'] or 'none'} (ratio {r['min_ratio']}), named "
              f"{r['named'] or 'none'}, params {r['params']}")


def test_own_family_subset(tmp_path):
    s = run_study(tmp_path, range(12), seed=1, duration=30.0, jobs=2, progress=False)
    _print(tmp_path)
    print({k: v for k, v in s.items() if k != "confusion"})
    assert s["none_cases"] == 2 and s["mixtures"] == 1
    assert s["false_alarms"] == 0
    # Lag-like effects the held-out part cannot tell apart are a tie, and the report names the
    # simplest with the others as its equivalents: a tie counts as such, not as a right name.
    assert s["named_or_equivalent_ge_3"] >= 0.75 * s["judged_ratio_ge_3"]
    assert s["names_right_ge_3"] >= 0.5 * s["judged_ratio_ge_3"]
    assert s["names_right_all"] >= 0.7 * s["with_effect"]
    assert s["params_right_ge_3"] >= 0.6 * s["names_right_ge_3"]
    assert s["heldout_never_rises"]


def test_another_simulator_subset(tmp_path):
    s = run_study(tmp_path, [0, 3, 5, 9], seed=2, duration=30.0, jobs=2, progress=False, simulator="other")
    _print(tmp_path)
    print({k: v for k, v in s.items() if k != "confusion"})
    assert s["none_cases"] == 1 and s["false_alarms"] == 0
    # Two of the three (the whole study: 22 of 30): case 0, a 1.9 ms delay at 6.0 x the noise,
    # comes out as rate-dependent hysteresis and a saturation under the Bouc-Wen simulation
    # (the same without the model-free starts), the study's one miss in ten at >= 3 x.
    assert s["names_right_all"] >= 0.6 * s["with_effect"]
    assert s["heldout_never_rises"]


def test_an_imperfect_simulation_with_nothing_missing_stays_silent(tmp_path):
    """Every stage parameter of the simulation 5-30 % off, no effect hidden (the none cases)."""
    s = run_study(tmp_path, [9, 10, 21], seed=3, duration=20.0, jobs=2, progress=False, mismatch=(0.05, 0.3))
    _print(tmp_path)
    assert s["none_cases"] == 3 and s["false_alarms"] == 0


def test_a_tie_is_decided_by_the_experiment_its_report_designed(tmp_path):
    """Multi-experiment study, one case (own family, seed 0, the first time_delay case), which
    one recording leaves tied: the report's next_experiment.csv run on the same hidden stage,
    both recordings diagnosed together.
    """
    from piezo_diagnosis.studies import blind_multi
    s = blind_multi.run_study(tmp_path, [0], seed=0, duration=30.0, jobs=0, progress=False)
    print((tmp_path / "summary.md").read_text())
    case = json.loads((tmp_path / "results.json").read_text())["cases"][0]
    assert case["designed"] and s["designed"] == 1
    assert case["multi"]["names_right"] and case["multi"]["params_right"], case["multi"]
    assert case["single"]["named_or_equivalent"]          # the first report called it a tie


def test_effects_concealed_in_the_real_recording(tmp_path):
    if not RECORDING.is_file():
        pytest.skip(f"real recording not present at {RECORDING} (it lives in the workplace's shared/data)")
    from piezo_diagnosis.studies import blind_real
    summary = blind_real.run_study(RECORDING, tmp_path, 11, seed=0, only=(1, 6, 8), progress=False)
    print(blind_real.markdown(summary))
    untouched = summary["baseline"]
    # The recording's own: its amplifier's bandwidth (test_real_recording.py), no false alarm.
    assert untouched["named"] == ["amplifier_bandwidth"] and untouched["nrmse_final"] < untouched["nrmse_plain"]
    rows = {r["index"]: r for r in summary["rows"]}
    # A drift (4.4x) is named beside the recording's own bandwidth; nothing is a false alarm.
    assert rows[8]["named_right"] and not any(r["false_alarm"] for r in rows.values())
    # A 22-sample delay (8x) is among the possible, within 3 samples: on top of the recording's
    # low-pass its held-out improvement under the one 1 Hz sine is 0.84 %, below the 1 % an
    # accepted effect must make (named at 5202d32, the low-pass then its equivalent: the old
    # one-pole low-pass could not round the switch-on step).
    found = rows[6]["unconfirmed_params"]["time_delay"]["delay_s"]
    assert "time_delay" in rows[6]["unconfirmed"] and abs(found - 0.0044) < 3 * 2e-4, rows[6]
    # A 7-sample delay (3.9x): not named (it was listed as possible before).
    assert not rows[1]["named"]


def test_a_real_recording_against_a_repeat_like_copy_of_itself(tmp_path):
    """Semi-real pair study (`make blind-pair`), four cases: the shared recording as the
    simulation and a copy of it with fresh noise of the recorded kind as the real run; a drift
    of 7.7 x the noise concealed in one copy is named with its rate (within 8 %), a lag of 16.9
    samples (6.5 x) in another with its value (within 5 %), a saturation of 4.4 x in a third
    with its level (within 3 % of its depth), the copy alone stays silent.
    """
    if not RECORDING.is_file():
        pytest.skip(f"real recording not present at {RECORDING} (it lives in the workplace's shared/data)")
    from piezo_diagnosis.studies import blind_pair
    s = blind_pair.run_study(RECORDING, tmp_path, 24, seed=0, jobs=2, only=(3, 5, 12, 14), progress=False)
    print(blind_pair.markdown(s))
    rows = {r["index"]: r for r in s["rows"]}
    assert rows[5]["effect"] == "output_drift" and rows[5]["named_right"] and rows[5]["param_ok"]
    # Estimated on the whole recording with Huber weights from the residual beside the drift
    # (from the simulation's own residual they had left it 13 % short).
    truth, found = rows[5]["params"]["drift_per_s"], rows[5]["found"]["output_drift"]["drift_per_s"]
    assert abs(found - truth) < 0.08 * truth
    # The copy keeps the switch-on step's ringing as a repeat run would (randomised with the
    # noise before 2026-12-21, it hid every lag): a shift of the simulation finds the lag.
    assert rows[12]["effect"] == "time_delay" and rows[12]["named_right"] and not rows[12]["false_alarm"]
    truth, found = rows[12]["params"]["delay_s"], rows[12]["found"]["time_delay"]["delay_s"]
    assert abs(found - truth) < 0.05 * truth
    # Fitted and judged beside the simulation's offset and gain alone (``judge.fit_apart``):
    # with the MPI surrogate's weights re-fitted beside it, which flatten its top, it was missed.
    assert rows[14]["effect"] == "saturation" and rows[14]["named_right"] and rows[14]["param_ok"]
    # Its level in the recording's frame (``selection.calibration_shift_at_clip``): within 3 %
    # of the clip's depth (the limit alone, without the offset and gain beside it: 17 % deep).
    truth, found = rows[14]["params"]["level"], rows[14]["found"]["saturation"]["level"]
    assert abs(found - truth) < 0.03 * (rows[14]["motion_max"] - truth)
    assert rows[3]["effect"] is None and rows[3]["named"] == []
