# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnose command: bad input, what it writes, and its statistics (ROS-free)."""
import dataclasses
import json

import numpy as np
import pytest
import yaml

from piezo_diagnosis import localise, statistics
from piezo_diagnosis.studies.blind import make_case, write_case
from piezo_hysteresis import physics
from piezo_diagnosis.cli import main
from piezo_hysteresis.sim.stage import AxisPlant


def write_csv(path, t, x, y, header="t,x,y"):
    np.savetxt(path, np.column_stack([t, x, y]), delimiter=",", header=header, comments="", fmt="%.9g")
    return path


@pytest.fixture(scope="module")
def case_files(tmp_path_factory):
    """A short blind case with a hidden drift, 12 s long."""
    d = tmp_path_factory.mktemp("case")
    case = make_case("output_drift", 0, seed=7, duration=12.0)
    real, sim = write_case(case, d)
    return real, sim, case["truth"]


def run(args, capsys):
    rc = main([str(a) for a in args])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


# ----------------------------------------------------------------------- bad input: exit 2
@pytest.mark.parametrize("content,message", [
    (None, "no such file"),
    ("", "empty file"),
    ("time,u,v\n0,1,2\n", "lacks column"),
    ("t,x,y\n0,1,2\n0.001,nan,2\n", "NaN"),
    ("t,x,y\n" + "".join(f"{k * 1e-3},{np.sin(k / 50)},{k}\n" for k in range(200)), "too short"),
])
def test_bad_real_recording_exits_2_with_one_line(tmp_path, capsys, content, message):
    path = tmp_path / "real.csv"
    if content is not None:
        path.write_text(content)
    rc, out, err = run(["--real", path, "--out", tmp_path / "out"], capsys)
    assert rc == 2
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_different_drive_signals_exit_2(tmp_path, capsys, case_files):
    real, _, _ = case_files
    data = np.loadtxt(real, delimiter=",", skiprows=1)
    other = write_csv(tmp_path / "sim.csv", data[:, 0], data[:, 1] * 1.01, data[:, 2])
    rc, _, err = run(["--real", real, "--sim", other, "--out", tmp_path / "out"], capsys)
    assert rc == 2 and "different drive signal" in err
    shorter = write_csv(tmp_path / "short.csv", data[:-5, 0], data[:-5, 1], data[:-5, 2])
    rc, _, err = run(["--real", real, "--sim", shorter, "--out", tmp_path / "out"], capsys)
    assert rc == 2 and "not the same drive signal" in err


def test_uneven_sampling_and_unknown_axis_exit_2(tmp_path, capsys, case_files):
    real, _, _ = case_files
    data = np.loadtxt(real, delimiter=",", skiprows=1)
    t = data[:, 0].copy()
    t[500:] += 0.5
    rc, _, err = run(["--real", write_csv(tmp_path / "gap.csv", t, data[:, 1], data[:, 2]), "--out", tmp_path / "o"],
                     capsys)
    assert rc == 2 and "uneven sampling" in err
    rc, _, err = run(["--real", real, "--axis", "w", "--out", tmp_path / "o"], capsys)
    assert rc == 2 and "axis" in err


def test_a_directory_that_is_not_a_bag_exits_2(tmp_path, capsys):
    (tmp_path / "bag").mkdir()
    rc, _, err = run(["--real", tmp_path / "bag", "--out", tmp_path / "o"], capsys)
    assert rc == 2 and "rosbag2" in err


# ----------------------------------------------------------------------- what it writes
@pytest.fixture(scope="module")
def drift_report(case_files, tmp_path_factory):
    real, sim, truth = case_files
    out = tmp_path_factory.mktemp("report")
    assert main(["--real", str(real), "--sim", str(sim), "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "report.json").read_text()), truth


def test_report_json_has_the_documented_fields(drift_report):
    out, report, _ = drift_report
    assert set(report) >= {"mismatch", "effects", "candidates", "segments", "holdout"}
    assert {c["name"] for c in report["candidates"]} == {e.name for e in physics.registered()}
    for c in report["candidates"]:
        assert set(c) >= {"name", "score", "accepted", "reason"} and c["reason"]
    for e in report["effects"]:
        assert set(e["params"]) >= set(physics.get(e["name"]).keys)
        assert e["nrmse_after"] < e["nrmse_before"] and 0 <= e["p_value"] < 1e-3
    assert report["final"]["nrmse_holdout"] < report["baseline"]["plain_play_nrmse_holdout"]
    assert report["nominal"]["name"] and set(report["nominal"]["options"]) == {"mpi", "stage", "sim"}
    for s in report["segments"]:
        assert s["phase"] in localise.PHASES and s["t_end"] >= s["t_start"]
    assert 0 < report["holdout"]["t_start"] < report["holdout"]["t_end"]
    assert report["mismatch"] == bool(report["effects"])


def test_the_hidden_drift_is_named_with_its_rate(drift_report):
    _, report, truth = drift_report
    assert truth["effects"] == ["output_drift"]
    assert [e["name"] for e in report["effects"]] == ["output_drift"]
    found = report["effects"][0]["params"]["drift_per_s"]
    assert found == pytest.approx(truth["params"]["output_drift"]["drift_per_s"], rel=0.2)
    # Selected on the split, estimated on the whole recording; the training-part value kept beside.
    assert report["effects"][0]["estimated_on"] == "whole recording"
    assert set(report["effects"][0]["params_training"]) == {"drift_per_s"}


def test_report_md_and_figures(drift_report):
    out, _, _ = drift_report
    md = (out / "report.md").read_text()
    assert "output_drift" in md and "## Candidates" in md
    for png in ("fig_strip.png", "fig_localise.png", "fig_candidates.png", "fig_holdout.png"):
        assert png in md and (out / png).stat().st_size > 10_000


def test_sim_params_yaml_switches_the_found_effect_on_in_the_stage(drift_report):
    """The YAML is a piezo_sim parameter file: on top of the stage's own parameters it switches
    the accepted effect on with its fitted value.
    """
    import dataclasses

    from piezo_hysteresis.sim.stage import DEFAULT_AXES
    out, report, _ = drift_report
    params = yaml.safe_load((out / "sim_params.yaml").read_text())["stage"]["ros__parameters"]
    fields = params["x"]
    assert fields["drift_per_s"] == pytest.approx(report["effects"][0]["params"]["drift_per_s"])
    plant = AxisPlant(dataclasses.replace(DEFAULT_AXES["x"], **fields))
    _, y = plant.run(np.zeros(2000))
    # At rest the stage's output moves at the fitted drift rate.
    slope = np.polyfit(np.arange(2000) * 1e-3, y, 1)[0]
    assert slope == pytest.approx(fields["drift_per_s"], rel=0.3, abs=3 * fields["sensor_noise"])
    assert (out / "weights.yaml").is_file()


# ----------------------------------------------------------------------- statistics
def test_improvement_p_value_is_calibrated_when_nothing_is_there():
    """Under the null (after = before + a shift unrelated to the noise) p is uniform."""
    rng = np.random.default_rng(3)
    n, sigma = 5000, 1e-3
    before = np.sin(np.linspace(0, 30, n))
    ps = []
    for _ in range(400):
        y = before + sigma * rng.standard_normal(n)
        after = before + 0.3 * sigma * rng.standard_normal() * np.cos(np.linspace(0, 30, n))
        ps.append(statistics.improvement_p_value(y, before, after, sigma))
    ps = np.array(ps)
    assert 0.02 < np.mean(ps < 0.05) < 0.09
    assert np.mean(ps < 1e-3) < 0.01


def test_improvement_p_value_detects_a_real_improvement():
    rng = np.random.default_rng(4)
    n, sigma = 5000, 1e-3
    truth = np.sin(np.linspace(0, 30, n))
    y = truth + sigma * rng.standard_normal(n)
    assert statistics.improvement_p_value(y, truth + 2 * sigma * np.cos(np.linspace(0, 30, n)), truth, sigma) < 1e-6


def test_noise_floor_ignores_slow_structure():
    rng = np.random.default_rng(5)
    r = 2e-3 * rng.standard_normal(20000) + 0.1 * np.sin(np.linspace(0, 20, 20000))
    assert statistics.noise_floor(r) == pytest.approx(2e-3, rel=0.05)


def test_drive_phases_find_steps_dwells_moves_and_reversals():
    ts = 1e-3
    x = np.concatenate([np.zeros(300), np.full(300, 5.0), np.linspace(5, 8, 300), np.linspace(8, 2, 300),
                        np.full(300, 2.0)])
    labels = localise.drive_phases(x, ts)
    assert labels[300] == "step" and labels[100] == "dwell" and labels[750] == "move"
    assert labels[900] == "reversal" and labels[-1] == "dwell"


def test_sim_params_quote_axis_names_for_ros():
    """ROS reads a bare y as a boolean; the YAML the diagnosis writes quotes every string."""
    from piezo_diagnosis.files import dump_ros_yaml
    text = dump_ros_yaml({"stage": {"ros__parameters": {"axes": ["x", "y"], "x": {"coupling_axis": "y", "a": 1.0}}}})
    assert '"y"' in text and "- y\n" not in text
    assert yaml.safe_load(text)["stage"]["ros__parameters"]["axes"] == ["x", "y"]


# ------------------------------------------------------------ a perfect simulation is silent
@pytest.mark.parametrize("seed", [11])
def test_a_perfect_simulation_is_told_nothing_is_missing(tmp_path, seed):
    """sim = the very stage of the recording without its sensor noise: no effect is named and
    the loop shape is not called a mismatch (issue 13: no false alarm on a perfect sim).
    """
    from piezo_diagnosis import diagnose
    from piezo_diagnosis.studies.blind import SAMPLE_TIME, drive
    from piezo_hysteresis.sim.stage import DEFAULT_AXES, noise_free_output

    rng = np.random.default_rng(seed)
    n = 20_000
    params = dataclasses.replace(DEFAULT_AXES["x"], sensor_noise=4e-3, seed=seed)
    x = drive(rng, n)
    t = np.arange(n) * SAMPLE_TIME
    plant = AxisPlant(params)
    real = write_csv(tmp_path / "real.csv", t, x, plant.sensor(plant.displacement_um(x)))
    sim = write_csv(tmp_path / "sim.csv", t, x, noise_free_output(params, x))
    report = diagnose(real, sim, out=tmp_path / "report", figures=False, jobs=2).to_dict()
    print(report["verdict"], [(e["name"], e["nrmse_after"]) for e in report["effects"]])
    assert report["effects"] == [] and report["hysteresis_model"] in (None, {}), report["verdict"]
    assert report["verdict"] == "no significant mismatch"


def test_a_reference_with_noise_of_its_own_is_judged_without_it():
    """A simulation that is a measurement carries noise a model identified on the recording
    lacks: counted, the noise-free model always "wins"; taken off, it wins only where it is
    better (here: where the reference lags).
    """
    rng = np.random.default_rng(5)
    n, sigma = 4000, 1e-3
    phase = np.linspace(0, 40, n)
    truth = np.sin(phase)
    ps_raw, ps_own = [], []
    for _ in range(200):
        y = truth + sigma * rng.standard_normal(n)
        second_run = truth + sigma * rng.standard_normal(n)
        ps_raw.append(statistics.improvement_p_value(y, second_run, truth, sigma))
        ps_own.append(statistics.improvement_p_value(y, second_run, truth, sigma, before_noise_rms=sigma))
    assert np.mean(np.array(ps_raw) < 1e-3) > 0.99
    assert 0.01 < np.mean(np.array(ps_own) < 0.05) < 0.1 and np.mean(np.array(ps_own) < 1e-3) < 0.02
    y = truth + sigma * rng.standard_normal(n)
    lagging_run = np.sin(phase - 0.002) + sigma * rng.standard_normal(n)
    assert statistics.improvement_p_value(y, lagging_run, truth, sigma, before_noise_rms=sigma) < 1e-6
