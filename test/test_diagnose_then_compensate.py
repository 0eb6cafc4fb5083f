# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The whole path of issue 30 over ROS: a raster scan on a stage that delays its drive by 3 ms,
its commands replayed open loop on the stage without the delay (the simulation), the
diagnosis of the two, and the scan run again with the dynamics.yaml it wrote.
"""
import subprocess

import yaml

from piezo_bringup.node_process import executable_path
from piezo_bringup.tracking_report import summarise_run


def diagnose(argv) -> int:
    """``ros2 run piezo_diagnosis diagnose ARGV`` as a process (the workspace tests depend on no
    package's tests: a test dependency on piezo_diagnosis made colcon run them after its 6 min).
    """
    done = subprocess.run([str(executable_path("piezo_diagnosis", "diagnose")), *argv], capture_output=True,
                          text=True, timeout=300)
    print(done.stdout, done.stderr)
    return done.returncode


HIDDEN = "stage:\n  ros__parameters:\n    x:\n      delay_s: 0.003\n"
SECONDS = 6.0


def run_loop(out, *args):
    cmd = [str(executable_path("piezo_bringup", "run_loop")), "--out", str(out), "--duration", str(SECONDS),
           "--rate-factor", "4", "--quiet", *map(str, args)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stdout + done.stderr
    return out / "bag"


def test_a_scan_tracks_better_with_the_dynamics_its_diagnosis_found(tmp_path):
    hidden = tmp_path / "hidden.yaml"
    hidden.write_text(HIDDEN)
    scan = ("--set", "raster", "--line-rate", "20", "--stage-params", hidden)
    first = run_loop(tmp_path / "first", *scan)
    simulation = run_loop(tmp_path / "sim", "--drive", first, "--seed", "1")      # its commands, no delay
    assert diagnose(["--real", str(first), "--sim", str(simulation), "--out", str(tmp_path / "diag"), "--no-figures",
                     "--quiet"]) == 0
    found = yaml.safe_load((tmp_path / "diag" / "dynamics.yaml").read_text())["effects"]
    print("dynamics.yaml:", found)
    assert set(found) == {"time_delay"} and abs(found["time_delay"]["delay_s"] - 0.003) < 1e-4
    second = run_loop(tmp_path / "second", *scan, "--dynamics", tmp_path / "diag" / "dynamics.yaml")
    before, after = (summarise_run(bag, ("x",), 1000, 0, "bipolar", str(hidden))[0] for bag in (first, second))
    print(before.line(), after.line(), sep="\n")
    assert before.lost_total == after.lost_total == 0
    assert after.report.nrmse(3) < before.report.nrmse(3) / 5
