# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Several recordings of one stage in one diagnosis: shared effects, told apart across rates (ROS-free)."""
import json

import numpy as np
import pytest

from piezo_diagnosis import diagnose_jointly
from piezo_diagnosis.cli import main as diagnose_cli
from piezo_hysteresis.physics import processors as effects
from piezo_hysteresis.sim.stage import DEFAULT_AXES, noise_free_output
from piezo_recordings.recording import RecordingError

RATE = 1000.0
NOISE = 3e-3


def run_at(freq, seconds, seed, effect=None):
    """A sine drive at ``freq`` ramped in over 3 periods: (real, sim) column mappings; the
    real stage has ``effect`` on its drive, the simulation has not.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE)) / RATE
    x = 6.0 * np.sin(2 * np.pi * freq * t) * np.clip(t * freq / 3, 0, 1)
    drive = x if effect is None else effect(x)
    real = noise_free_output(DEFAULT_AXES["x"], drive) + NOISE * rng.standard_normal(t.size)
    return {"t": t, "x": x, "y": real}, {"t": t, "x": x, "y": noise_free_output(DEFAULT_AXES["x"], x)}


def joint(freqs, effect, seconds=6.0):
    pairs = [run_at(f, seconds, i, effect) for i, f in enumerate(freqs)]
    return diagnose_jointly([r for r, _ in pairs], [s for _, s in pairs]).to_dict()


def test_a_delay_and_a_low_pass_together_are_both_named_with_their_values():
    """A 2 ms delay before a 15 Hz low-pass, under 1, 5 and 20 Hz sines: neither alone predicts
    every rate. The simulation is calibrated with one gain for all recordings (re-fitted with
    the effects), the delay acts on the low-passed drive, and the low-pass is fitted again
    beside the delay: both come out within 1 %.
    """
    found = joint((1.0, 5.0, 20.0), lambda x: effects.FirstOrderLowPass(15.0, 1 / RATE)(
        effects.TimeDelay(0.002, 1 / RATE)(x)))
    values = {e["name"]: e["params"] for e in found["effects"]}
    print("jointly:", values, found["nominal"])
    assert set(values) == {"time_delay", "amplifier_bandwidth"}, found["verdict"]
    assert values["time_delay"]["delay_s"] == pytest.approx(0.002, rel=0.01)
    assert values["amplifier_bandwidth"]["cutoff_hz"] == pytest.approx(15.0, rel=0.01)
    assert found["nominal"]["directions_shared"] and found["nominal"]["shared_gain"] == pytest.approx(1.0, abs=0.5)


def test_a_low_pass_is_named_alone_across_rates_with_its_cutoff():
    """In an 8 s run at 20 Hz alone the single diagnosis named this low-pass and a 0.18 ms delay;
    jointly the low-pass is alone, its cutoff within 1 % (38.8 Hz when each recording's simulation
    had a gain of its own, which took up part of the attenuation at its rate).
    """
    found = joint((1.0, 5.0, 20.0), lambda x: effects.FirstOrderLowPass(40.0, 1 / RATE)(x))
    assert [e["name"] for e in found["effects"]] == ["amplifier_bandwidth"], found["verdict"]
    effect = found["effects"][0]
    print("jointly:", effect["params"], "per recording", effect["score_per_recording"], "across",
          effect["score_across_recordings"], {n: t["reason"][:90] for n, t in found["tried"].items()})
    assert effect["params"]["cutoff_hz"] == pytest.approx(40.0, rel=0.01)
    assert len(effect["score_per_recording"]) == len(effect["score_across_recordings"]) == 3
    assert min(effect["score_across_recordings"]) > 0.3           # fitted on two rates, predicts the third
    assert len(found["recordings"]) == 3


def test_recordings_with_nothing_missing_stay_silent():
    found = joint((2.0, 10.0), None)
    assert found["effects"] == [], found["verdict"]


def _write(path, columns):
    np.savetxt(path, np.column_stack([columns["t"], columns["x"], columns["y"]]), delimiter=",", header="t,x,y",
               comments="")


def test_the_command_takes_several_recordings_paired_with_their_simulations(tmp_path):
    files = []
    for i, f in enumerate((2.0, 10.0)):
        real, sim = run_at(f, 4.0, i)
        _write(tmp_path / f"r{i}.csv", real)
        _write(tmp_path / f"s{i}.csv", sim)
        files.append((tmp_path / f"r{i}.csv", tmp_path / f"s{i}.csv"))
    out = tmp_path / "out"
    argv = ["--real", *map(str, (r for r, _ in files)), "--sim", *map(str, (s for _, s in files)), "--out", str(out),
            "--quiet"]
    assert diagnose_cli(argv) == 0
    report = json.loads((out / "report.json").read_text())
    assert [r["source"] for r in report["recordings"]] == [str(r) for r, _ in files]
    assert "| 2 |" in (out / "report.md").read_text()
    with pytest.raises(SystemExit):            # two recordings, one simulation: refused before any work
        diagnose_cli(["--real", str(files[0][0]), str(files[1][0]), "--sim", str(files[0][1]), "--out", str(out)])
    with pytest.raises(RecordingError, match="pair by order"):
        diagnose_jointly([str(files[0][0]), str(files[1][0])], [str(files[0][1])])
    with pytest.raises(RecordingError, match="at least two"):
        diagnose_jointly([str(files[0][0])])
    assert diagnose_cli(["--real", str(files[0][0]), str(tmp_path / "missing.csv"), "--out", str(out),
                         "--quiet"]) == 2
