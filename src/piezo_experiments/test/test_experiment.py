# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The paper experiment runner: JSON layout, determinism, N_t = 7 beating N_t = 1 on set B."""
import json
import subprocess
import sys

import pytest

from piezo_experiments.experiment import PAPER_CONFIGS, main, run_paper

DURATION = 20.0


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    run_paper(out, DURATION, seed=0, configs=list(PAPER_CONFIGS))
    return out, json.loads((out / "results.json").read_text())


def test_results_json_has_the_paper_keys(results):
    out, r = results
    for set_name in ("set_A", "set_B"):
        assert set(r[set_name]) == {"uncompensated", "Nk1000_Nt1", "Nk1000_Nt7", "Nk4000_Nt1", "Nk4000_Nt7"}
        assert all(0 < v < 1 for v in r[set_name].values())
        details = r["details"][set_name]["Nk1000_Nt7"]
        assert len(details["nrmse_per_database"]) == DURATION and len(details["weights"]) == DURATION
    for fig in ("fig4.png", "fig5.png", "fig6.png", "fig_weights.png"):
        assert (out / fig).stat().st_size > 10_000


def test_same_command_same_numbers(tmp_path):
    """Two invocations of the command give the same numbers, within ProxQP's reproducibility.

    ProxQP's solution can differ in its 9th digit between processes (its SIMD rounding
    follows where its internal buffers land); the N_t = 7 window keeps that at 1e-8
    relative, the ill-conditioned one-database QP (N_t = 1) amplifies it (0.1 % measured in
    one CI run). The uncompensated rows involve no QP and must agree to the bit.
    """
    # The two processes side by side (one per core).
    runs = {name: subprocess.Popen([sys.executable, "-m", "piezo_experiments.experiment", "paper", "--out",
                                    str(tmp_path / name), "--duration", "12", "--configs", "uncompensated",
                                    "Nk1000_Nt1", "Nk1000_Nt7"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for name in ("first", "second")}
    outputs = []
    for name, run in runs.items():
        _, stderr = run.communicate(timeout=300)
        assert run.returncode == 0, stderr
        outputs.append(json.loads((tmp_path / name / "results.json").read_text()))
    first, second = outputs
    for part in ("set_A", "set_B"):
        for source in (first, second):
            assert set(source[part]) == {"uncompensated", "Nk1000_Nt1", "Nk1000_Nt7"}
        assert first[part]["uncompensated"] == second[part]["uncompensated"]
        assert first[part]["Nk1000_Nt7"] == pytest.approx(second[part]["Nk1000_Nt7"], rel=1e-6)
        assert first[part]["Nk1000_Nt1"] == pytest.approx(second[part]["Nk1000_Nt1"], rel=0.05)
        assert first["from_second_database"][part]["Nk1000_Nt7"] == pytest.approx(
            second["from_second_database"][part]["Nk1000_Nt7"], rel=1e-6)


def test_window_of_seven_beats_one_database_on_set_b(results):
    _, r = results
    assert r["set_B"]["Nk1000_Nt7"] < 0.75 * r["set_B"]["Nk1000_Nt1"]
    assert r["from_second_database"]["set_B"]["Nk1000_Nt7"] < r["set_B"]["uncompensated"] / 5


def test_bad_recording_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n")
    assert main(["recording", "--csv", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "lacks column(s) y" in err and len(err.splitlines()) == 1
