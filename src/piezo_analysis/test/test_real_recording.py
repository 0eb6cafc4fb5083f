"""The MPI core on a real piezo recording (../shared/data, read in place, never copied)."""
import os
import pathlib

import numpy as np
import pytest

from piezo_analysis.fit import fit_mpi, fit_plain_play
from piezo_analysis.recording import load_csv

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


def test_mpi_beats_plain_play_fit_on_held_out_cycles(recording):
    """Identify on the first 3 driven cycles (1 Hz), predict the remaining ~3.7 cycles."""
    x, y = recording.x, recording.y
    switch_on = int(np.flatnonzero(x != 0)[0])
    train_end = switch_on + int(round(3.0 / recording.sample_time))
    held_out = slice(train_end, None)
    plain = fit_plain_play(x, y, switch_on, train_end)
    mpi = fit_mpi(x, y, switch_on, train_end, sample_time=recording.sample_time, output_unit="um")
    plain_nrmse, mpi_nrmse = plain.nrmse(y, held_out), mpi.nrmse(y, held_out)
    print(f"held-out NRMSE: MPI {mpi_nrmse:.4f}, plain play LS {plain_nrmse:.4f}")
    assert plain_nrmse < 0.02      # the baseline is a real fit (about 0.011 expected)
    assert mpi_nrmse < plain_nrmse


def test_experiment_recording_mode(recording, tmp_path):
    """`experiment recording` on the real CSV: three drive periods to train, the rest held out."""
    import json

    from piezo_analysis.experiment import main
    assert main(["recording", "--csv", str(RECORDING), "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "results.json").read_text())
    assert result["train"]["t_start"] == pytest.approx(3.2572, abs=1e-3)
    assert result["train"]["t_end"] - result["train"]["t_start"] == pytest.approx(3.0, abs=0.01)
    assert result["nrmse_holdout"]["mpi"] < result["nrmse_holdout"]["plain_play"]
    assert (tmp_path / "recording.png").is_file()


def test_diagnosis_of_the_real_recording_runs_and_says_what_it_found(recording, tmp_path):
    """README: no candidate passes on this recording; the report says so instead of guessing."""
    import json

    from piezo_analysis.diagnosis.cli import main
    assert main(["--real", str(RECORDING.resolve()), "--out", str(tmp_path), "--quiet", "--no-figures"]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    # What the README reports for this recording; a change of method must update both.
    assert report["verdict"] == "structured residual that no candidate explains"
    assert not report["mismatch"] and report["effects"] == []
    assert report["final"]["residual_rms_over_noise"] > 5
    assert len(report["candidates"]) == 9 and (tmp_path / "sim_params.yaml").is_file()
