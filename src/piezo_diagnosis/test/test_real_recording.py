# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis of the real piezo recording (../shared/data, read in place, never copied)."""
import os
import pathlib

import pytest

from piezo_diagnosis import diagnose

# The workplace's shared/ lies beside the repository; PIEZO_SHARED_DIR overrides that.
SHARED = pathlib.Path(os.environ.get("PIEZO_SHARED_DIR", pathlib.Path(__file__).resolve().parents[3].parent / "shared"))
RECORDING = SHARED / "data" / "smarthysteresis_150V_1Hz" / "piezo_150V_1Hz.csv"


def test_diagnosis_of_the_real_recording_runs_and_says_what_it_found(tmp_path):
    """docs/diagnosis.md: on this recording the paper's 11/11 MPI is too coarse (the hysteresis
    model is the finding), the amplifier's bandwidth (1-2.25 kHz at 5 kHz sampling: the 87 V
    switch-on step it rounds, which a model without it steps at once) is the one effect named,
    and the final model beats the plain play fit.
    """
    if not RECORDING.resolve().is_file():
        pytest.skip(f"real recording not present at {RECORDING.resolve()} (it lives in the workplace's "
                    "shared/data, outside the project)")
    report = diagnose(RECORDING.resolve(), out=tmp_path, figures=False).to_dict()
    # What docs/diagnosis.md reports for this recording; a change of method must update both.
    assert [e["name"] for e in report["effects"]] == ["amplifier_bandwidth"]
    assert 1000.0 < report["effects"][0]["params"]["cutoff_hz"] < 2250.0
    assert report["hysteresis_model"] and report["hysteresis_model"]["name"] == "hysteresis_model"
    assert report["final"]["nrmse_holdout"] < 0.5 * report["baseline"]["plain_play_nrmse_holdout"]
    assert len(report["candidates"]) == 9
    assert (tmp_path / "sim_params.yaml").is_file() and (tmp_path / "weights.yaml").is_file()


def test_a_drift_concealed_in_the_real_recording_is_estimated_on_all_of_it(tmp_path):
    """The semi-real study's case 8 (a drift of 4.4 x the noise floor): the free-weight MPI
    identified on the training part alone followed half of the drift's slope (training
    estimate 0.019 of 0.037 V/s); identified again on the whole recording beside the drift it
    follows almost none, and the estimate comes within 15 % (it was 17 % short when the whole
    recording was fitted against the training part's MPI).
    """
    if not RECORDING.resolve().is_file():
        pytest.skip(f"real recording not present at {RECORDING.resolve()} (it lives in the workplace's "
                    "shared/data, outside the project)")
    import numpy as np

    from piezo_diagnosis.studies.blind_real import make_cases
    case = make_cases(RECORDING.resolve(), 9, seed=0, only=[8])[-1]
    assert case["effect"] == "output_drift"
    report = diagnose({"t": case["t"], "x": case["x"], "y": case["y"]}, figures=False).to_dict()
    found = {e["name"]: e for e in report["effects"]}
    assert set(found) == {"output_drift", "amplifier_bandwidth"}     # the recording's own bandwidth beside it
    drift = found["output_drift"]
    assert drift["estimated_on"].startswith("whole recording, the nominal identified again")
    truth = case["params"]["drift_per_s"]
    assert abs(drift["params"]["drift_per_s"] - truth) < 0.15 * truth
    assert abs(drift["params_training"]["drift_per_s"] - truth) > abs(drift["params"]["drift_per_s"] - truth)
    assert np.isfinite(report["final"]["nrmse_holdout"])
