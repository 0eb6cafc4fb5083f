# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The whole path of issue 30 over ROS: a raster scan on a stage that delays its drive by 3 ms,
its commands replayed open loop on the stage without the delay (the simulation), the
diagnosis of the two, and the scan run again with the dynamics.yaml it wrote.

The figure of both runs (fig_diagnose_then_compensate.png) is written beside the runs, and
into ``$PIEZO_FIGURES`` when that names a folder (``make paths``).
"""
import os
import pathlib

import yaml

from loop_fixture import diagnose_command, run_loop_command
from piezo_bringup.tracking_report import summarise_run
from piezo_experiments.figures import scan_figure


HIDDEN = "stage:\n  ros__parameters:\n    x:\n      delay_s: 0.003\n"
SECONDS = 6.0
LINE_RATE = 20.0


def run_loop(out, *args):
    return run_loop_command(out, "--duration", SECONDS, "--rate-factor", 4, *args)


def test_a_scan_tracks_better_with_the_dynamics_its_diagnosis_found(tmp_path):
    hidden = tmp_path / "hidden.yaml"
    hidden.write_text(HIDDEN)
    scan = ("--set", "raster", "--line-rate", LINE_RATE, "--stage-params", hidden)
    first = run_loop(tmp_path / "first", *scan)
    simulation = run_loop(tmp_path / "sim", "--drive", first, "--seed", "1")      # its commands, no delay
    assert diagnose_command("--real", first, "--sim", simulation, "--out", tmp_path / "diag", "--no-figures",
                            "--quiet") == 0
    found = yaml.safe_load((tmp_path / "diag" / "dynamics.yaml").read_text())["effects"]
    print("dynamics.yaml:", found)
    assert set(found) == {"time_delay"} and abs(found["time_delay"]["delay_s"] - 0.003) < 1e-4
    second = run_loop(tmp_path / "second", *scan, "--dynamics", tmp_path / "diag" / "dynamics.yaml")
    before, after = (summarise_run(bag, ("x",), 1000, 0, "bipolar", str(hidden))[0] for bag in (first, second))
    print(before.line(), after.line(), sep="\n")
    assert before.lost_total == after.lost_total == 0
    assert after.report.nrmse(3) < before.report.nrmse(3) / 5
    n = min(before.report.y.shape[0], after.report.y.shape[0])
    title = (f"raster {LINE_RATE:g} lines/s on a stage delaying its drive by 3 ms\nNRMSE from database 3 "
             f"{before.report.nrmse(3):.4f} (MPI) -> {after.report.nrmse(3):.4f} (with the diagnosed dynamics.yaml)")
    for folder in filter(None, (tmp_path, os.environ.get("PIEZO_FIGURES"))):
        path = scan_figure({"first run, MPI": before.report.y[:n],
                            "again with the diagnosed dynamics.yaml": after.report.y[:n]},
                           before.report.y_desired[:n], 1e-3, int(round(2 / LINE_RATE / 1e-3)), title,
                           pathlib.Path(folder) / "fig_diagnose_then_compensate.png", start=3000)
        assert path.stat().st_size > 0
