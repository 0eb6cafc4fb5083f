# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The MPI core on a real piezo recording (../shared/data, read in place, never copied)."""
import os
import pathlib

import numpy as np
import pytest

from piezo_hysteresis.identification.recording_fit import fit_mpi, fit_plain_play
from piezo_recordings.recording import load_csv

# The workplace's shared/ lies beside the repository; PIEZO_SHARED_DIR overrides that.
SHARED = pathlib.Path(os.environ.get("PIEZO_SHARED_DIR", pathlib.Path(__file__).resolve().parents[3].parent / "shared"))
RECORDING = SHARED / "data" / "smarthysteresis_150V_1Hz" / "piezo_150V_1Hz.csv"


@pytest.fixture(scope="module")
def recording():
    path = RECORDING.resolve()
    if not path.is_file():
        pytest.skip(f"real recording not present at {path} (it lives in the workplace's shared/data, "
                    "outside the project)")
    return load_csv(path)


def split(recording):
    from piezo_hysteresis.identification.recording_fit import drive_start
    x = recording.x
    lead = drive_start(x)
    return lead, lead + (len(x) - lead) // 2


def test_mpi_beats_plain_play_fit_on_held_out_cycles(recording):
    """Identify on the first half of the driven part (1 Hz, from the switch-on), predict the rest."""
    x, y = recording.x, recording.y
    lead, train_end = split(recording)
    assert recording.t[lead] == pytest.approx(3.2572, abs=1e-3)
    held_out = slice(train_end, None)
    plain = fit_plain_play(x, y, lead, train_end)
    mpi = fit_mpi(x, y, lead, train_end, sample_time=recording.sample_time, output_unit="um")
    plain_nrmse, mpi_nrmse, qp_nrmse = plain.nrmse(y, held_out), mpi.nrmse(y, held_out), \
        mpi.nrmse(y, held_out, mpi.qp_prediction)
    print(f"held-out NRMSE: MPI {mpi_nrmse:.4f} (QP alone {qp_nrmse:.4f}), plain play LS {plain_nrmse:.4f}")
    assert plain_nrmse < 0.02      # the baseline is a real fit (about 0.011 expected)
    assert mpi_nrmse < qp_nrmse < plain_nrmse


def test_shifting_the_drive_to_unipolar_and_rescaling_the_output_changes_nothing(recording):
    """x + 150 V (0 ... 300 V) and y * 10 - 100 (another unit, an offset): the same held-out error."""
    x, y = recording.x, recording.y
    lead, train_end = split(recording)
    held_out = slice(train_end, None)
    ts = recording.sample_time
    original = fit_mpi(x, y, lead, train_end, sample_time=ts, n_eigenvalues=4)
    moved = fit_mpi(x + 150.0, 10.0 * y - 100.0, lead, train_end, sample_time=ts, n_eigenvalues=4)
    a, b = original.nrmse(y, held_out), moved.nrmse(10.0 * y - 100.0, held_out)
    print(f"held-out NRMSE: original {a:.8f}, shifted and rescaled {b:.8f}")
    assert abs(a - b) <= 1e-6
    np.testing.assert_allclose((moved.prediction + 100.0) / 10.0, original.prediction, atol=1e-5 * np.ptp(y))


def test_experiment_recording_mode(recording, tmp_path):
    """`experiment recording` on the real CSV: half the driven part to train, weights written."""
    import json

    from piezo_experiments.experiment import main
    from piezo_hysteresis.runtime.weights_file import load_weights
    assert main(["recording", "--csv", str(RECORDING), "--out", str(tmp_path), "--unit", "um"]) == 0
    result = json.loads((tmp_path / "results.json").read_text())
    assert result["train"]["t_start"] == pytest.approx(3.2572, abs=1e-3)
    assert result["train"]["t_end"] - result["train"]["t_start"] == pytest.approx(3.37, abs=0.01)
    h = result["nrmse_holdout"]
    eq10 = result["nrmse_holdout_eq10"]
    assert h["mpi"] < h["plain_play"] and eq10["mpi"] < eq10["plain_play"]
    weights, meta = load_weights(tmp_path / "weights.yaml")
    assert weights.structure.output_unit == "um" and weights.structure.offset
    assert meta["nrmse_holdout"] == pytest.approx(h["mpi"])
    assert (tmp_path / "recording.png").is_file()
