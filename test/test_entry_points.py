# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Command-line entry points run through `ros2 run` as a user would (env.sh's minimal ros2 here)."""
import re
import subprocess


def test_demo_runs_and_compensation_wins(tmp_path):
    # --out: the default out/demo-<time> would pile up a bag per `make test` in the tree.
    out = subprocess.run(["ros2", "run", "piezo_bringup", "demo", "--duration", "8", "--rate-factor", "2",
                          "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    m = re.search(r"from database 3 on:\s+uncompensated ([\d.]+)\s+compensated ([\d.]+)", out.stdout)
    assert m, out.stdout
    assert float(m.group(2)) < float(m.group(1)) / 5


def test_ros2_run_reports_unknown_executables():
    out = subprocess.run(["ros2", "run", "piezo_bringup", "no_such_tool"], capture_output=True, text=True)
    assert out.returncode != 0 and "No executable found" in out.stderr


def test_ros2_run_prints_the_exit_message_of_a_failing_node(tmp_path):
    """As ros2run: the node runs as a child, its exit code comes back, with the message."""
    (tmp_path / "bag").mkdir()
    out = subprocess.run(["ros2", "run", "piezo_bringup", "run_loop", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "[ros2run]: Process exited with failure 2" in out.stdout, out


def test_ros2_run_prefix_and_pkg_commands():
    out = subprocess.run(["ros2", "run", "--prefix", "env PIEZO_PREFIX_CHECK=1", "piezo_bringup", "run_loop",
                          "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "--rate-factor" in out.stdout, out.stderr
    prefix = subprocess.run(["ros2", "pkg", "prefix", "piezo_recorder"], capture_output=True, text=True).stdout.strip()
    full = subprocess.run(["ros2", "pkg", "executables", "--full-path", "piezo_recorder"],
                          capture_output=True, text=True).stdout.split()
    assert f"{prefix}/lib/piezo_recorder/recorder" in full
    short = subprocess.run(["ros2", "pkg", "executables", "piezo_sim"], capture_output=True, text=True).stdout
    assert "piezo_sim stage" in short


def test_loop_tools_refuse_an_existing_bag_with_exit_code_2(tmp_path):
    (tmp_path / "bag").mkdir()
    for tool in ("run_loop", "demo"):
        out = subprocess.run(["ros2", "run", "piezo_bringup", tool, "--out", str(tmp_path)],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, (tool, out.stderr)
        assert "exists already" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_experiment_refuses_a_missing_csv_with_exit_code_2(tmp_path):
    out = subprocess.run(["ros2", "run", "piezo_experiments", "experiment", "recording", "--csv",
                          str(tmp_path / "absent.csv"), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no such file" in out.stderr and "Traceback" not in out.stderr


def test_a_second_sigint_during_shutdown_is_not_a_traceback():
    """`ros2 launch` + Ctrl-C: every node gets SIGINT from the terminal and again from launch."""
    import signal
    import time

    from piezo_bringup import node_process
    p = node_process.start("piezo_identifier", "identifier", ["--ros-args", "-p", "axis:=x"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(4.0)                                   # up and spinning
        node_process.signal_group(p, signal.SIGINT)
        time.sleep(0.02)
        node_process.signal_group(p, signal.SIGINT)
        out, _ = p.communicate(timeout=30)
    finally:
        node_process.stop(p)
    assert p.returncode == 0 and "Traceback" not in out, out
