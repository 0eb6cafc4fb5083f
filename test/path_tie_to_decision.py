# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The whole path of issue 28 over ROS: a tie under one drive, the experiment the report designs
run on the simulated stage (``run_loop --drive``), and both recordings diagnosed together.

The stage hides a 3 ms delay of its drive (``--stage-params``); its simulation is the same
stage without it (another seed: noise of its own). docs/diagnosis.md has the commands.
``make paths`` runs it (about a minute; not in make test, which has its parts: the tie and the
designed drive offline in test_experiment_design.py, the joint diagnosis in test_joint.py,
``run_loop --drive`` in test_diagnose_then_compensate.py).
"""
import json

import numpy as np

from loop_fixture import diagnose_command, run_loop_command


HIDDEN = "stage:\n  ros__parameters:\n    x:\n      delay_s: 0.003\n"


def run_drive(out, drive, seconds, hidden=None, seed=0):
    extra = ("--stage-params", hidden) if hidden is not None else ()
    return run_loop_command(out, "--drive", drive, "--duration", f"{seconds:.3f}", "--rate-factor", 4, "--seed", seed,
                            *extra)


def test_a_tie_is_decided_by_the_designed_drive_run_over_ros(tmp_path):
    hidden = tmp_path / "hidden.yaml"
    hidden.write_text(HIDDEN)
    t = np.arange(12000) * 1e-3
    sine = tmp_path / "sine.csv"
    np.savetxt(sine, np.column_stack([t, 4.5 * np.sin(2 * np.pi * t) * np.clip(t / 3, 0, 1)]), delimiter=",",
               header="t,x", comments="")
    real1, sim1 = run_drive(tmp_path / "real1", sine, 12.0, hidden), run_drive(tmp_path / "sim1", sine, 12.0, seed=1)
    assert diagnose_command("--real", real1, "--sim", sim1, "--out", tmp_path / "one", "--no-figures", "--quiet") == 0
    first = json.loads((tmp_path / "one" / "report.json").read_text())
    tied = [q["name"] for e in first["effects"] for q in e["equivalent"]] + [u["name"] for u in first["unconfirmed"]]
    print("one sine:", [e["name"] for e in first["effects"]], "tied with", tied)
    assert tied, "no tie under the sine: the case no longer tests the path"
    designed = tmp_path / "one" / "next_experiment.csv"
    seconds = float(np.loadtxt(designed, delimiter=",", skiprows=1)[-1, 0]) + 1e-3
    real2 = run_drive(tmp_path / "real2", designed, seconds, hidden)
    sim2 = run_drive(tmp_path / "sim2", designed, seconds, seed=1)
    assert diagnose_command("--real", real1, real2, "--sim", sim1, sim2, "--out", tmp_path / "both", "--quiet") == 0
    both = json.loads((tmp_path / "both" / "report.json").read_text())
    print("jointly:", [(e["name"], e["params"], e["equivalent"]) for e in both["effects"]])
    assert [(e["name"], e["equivalent"]) for e in both["effects"]] == [("time_delay", [])]
    assert abs(both["effects"][0]["params"]["delay_s"] - 0.003) < 0.05 * 0.003
