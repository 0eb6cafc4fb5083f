# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis from Python, without ROS: ``diagnose`` on arrays and files, the report as an object."""
import dataclasses
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from piezo_diagnosis import Recording, RecordingError, Report, diagnose
from piezo_diagnosis.nominal import StageNominal
from piezo_diagnosis.nominal.stage import stage_base_parameters
from piezo_diagnosis.studies.blind import SAMPLE_TIME, drive
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant, noise_free_output


def _stage_recording(axis: str, seed: int = 3, n: int = 12_000):
    """A recording of the simulated stage's ``axis`` and its noise-free simulation, as columns."""
    rng = np.random.default_rng(seed)
    params = dataclasses.replace(DEFAULT_AXES[axis], sensor_noise=2e-3, seed=seed)
    x = drive(rng, n)
    t = np.arange(n) * SAMPLE_TIME
    plant = AxisPlant(params)
    return {"t": t, "x": x, "y": plant.sensor(plant.displacement_um(x))}, {"t": t, "x": x,
                                                                           "y": noise_free_output(params, x)}


@pytest.fixture(scope="module")
def y_axis():
    real, _ = _stage_recording("y")
    return real, diagnose(real, axis="y")


def test_arrays_in_a_report_out_and_no_file_written(y_axis, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _, report = y_axis
    assert isinstance(report, Report) and report.axis == "y"
    assert report.verdict == "no significant mismatch" and report.effects == [] and not report.mismatch
    doc = report.to_dict()
    assert json.loads(json.dumps(doc)) == doc                  # report.json as it would be written
    assert doc["axis"] == "y" and doc["final"]["nrmse_holdout"] < doc["baseline"]["plain_play_nrmse_holdout"]
    assert list(tmp_path.iterdir()) == []


def test_a_y_axis_recording_is_judged_against_the_y_axis_stage_model(y_axis):
    """The stage model re-calibrated on a y recording is the y axis' (it was the x axis' whatever
    the axis: ``Diagnosis.fit`` did not pass it on).
    """
    real, report = y_axis
    nominal = report.nominal_model
    assert isinstance(nominal, StageNominal), report.nominal["name"]      # a stage recording: the stage fits best
    assert nominal.axis == "y"
    ts = nominal.model.base.sample_time_s                               # (the recording's, as measured)
    assert nominal.model.base == stage_base_parameters("y", real["x"], ts)
    assert nominal.model.base != stage_base_parameters("x", real["x"], ts)


def test_a_simulation_is_given_as_arrays_too_and_its_surrogate_is_of_the_axis():
    real, sim = _stage_recording("z", n=8_000)
    report = diagnose(real, sim, axis="z")
    assert report.nominal["name"].startswith("the simulation as given")
    surrogate = report.nominal_model.surrogate
    assert getattr(surrogate, "axis", "z") == "z"                 # (a free-weight MPI has no axis)
    assert report.effects == []


def test_files_are_written_where_asked(tmp_path):
    real, _ = _stage_recording("x", n=6_000)
    rec = Recording(real["t"], real["x"], real["y"], "a lab recording")
    report = diagnose(rec, out=tmp_path / "out", figures=False)
    written = json.loads((tmp_path / "out" / "report.json").read_text())
    assert written == report.to_dict()
    assert {p.name for p in (tmp_path / "out").iterdir()} == {"report.json", "sim_params.yaml", "weights.yaml"}


@pytest.mark.parametrize("columns,message", [
    ({"t": [0.0, 1e-3], "x": [0.0, 1.0]}, "no column(s) y"),
    ({"t": np.arange(3) * 1e-3, "x": [0.0, np.nan, 1.0], "y": [0.0, 1.0, 2.0]}, "column x has a NaN"),
    ({"t": [0.0, 1e-3, 1e-3], "x": [0.0, 1.0, 2.0], "y": [0.0, 1.0, 2.0]}, "time does not strictly increase"),
    ({"t": np.arange(4) * 1e-3, "x": np.zeros(3), "y": np.zeros(4)}, "1-D of one length"),
    ({"t": np.arange(200) * 1e-3, "x": np.sin(np.arange(200)), "y": np.arange(200.0)}, "too short"),
    ([1.0, 2.0, 3.0], "a mapping of columns"),
])
def test_bad_arrays_are_refused_with_the_reason(columns, message):
    with pytest.raises(RecordingError, match=re.escape(message)):
        diagnose(columns)


def test_the_package_runs_as_a_module_without_ros(tmp_path):
    """``python -m piezo_diagnosis`` with rclpy unimportable: the diagnosis needs no ROS."""
    real, _ = _stage_recording("x", n=1_000)
    csv = tmp_path / "rec.csv"
    np.savetxt(csv, np.column_stack([real["t"], real["x"], real["y"]]), delimiter=",", header="t,x,y",
               comments="")
    blocker = tmp_path / "blocker"
    for name in ("rclpy", "ament_index_python", "piezo_msgs", "piezo_ros"):
        (blocker / name).mkdir(parents=True)
        (blocker / name / "__init__.py").write_text(f"raise ImportError('{name} is not here')\n")
    code = ("import sys; sys.path.insert(0, sys.argv[1]); sys.argv = sys.argv[1:]; "
            "import runpy; runpy.run_module('piezo_diagnosis', run_name='__main__')")
    run = subprocess.run([sys.executable, "-c", code, str(blocker), "--real", str(csv), "--out", str(tmp_path / "o"),
                          "--no-figures", "--quiet"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "o" / "report.json").is_file()
