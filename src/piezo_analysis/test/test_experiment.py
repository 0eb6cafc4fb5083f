"""The paper experiment runner: JSON layout, determinism, N_t = 7 beating N_t = 1 on set B."""
import json
import subprocess
import sys

import pytest

from piezo_analysis.experiment import PAPER_CONFIGS, main, run_paper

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
    """Two invocations of the command give identical results.json, N_t = 1 included.

    Within one process a repeated run can differ in the 9th digit of the weights (ProxQP's
    SIMD rounding follows where its internal buffers land on the heap), which the
    ill-conditioned one-database QP can amplify; each command allocates in the same order,
    so separate invocations agree to the bit.
    """
    outputs = []
    for name in ("first", "second"):
        out = tmp_path / name
        run = subprocess.run([sys.executable, "-m", "piezo_analysis.experiment", "paper", "--out", str(out),
                              "--duration", "12", "--configs", "uncompensated", "Nk1000_Nt1", "Nk1000_Nt7"],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        outputs.append(json.loads((out / "results.json").read_text()))
    assert outputs[0] == outputs[1]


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
