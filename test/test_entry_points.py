"""Command-line entry points run through `ros2 run` as a user would (env.sh's minimal ros2 here)."""
import re
import subprocess


def test_demo_runs_and_compensation_wins(tmp_path):
    # --out: the default out/demo-<time> would pile up a bag per `make test` in the tree.
    out = subprocess.run(["ros2", "run", "piezo_analysis", "demo", "--duration", "12", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    m = re.search(r"from database 3 on:\s+uncompensated ([\d.]+)\s+compensated ([\d.]+)", out.stdout)
    assert m, out.stdout
    assert float(m.group(2)) < float(m.group(1)) / 5


def test_ros2_run_reports_unknown_executables():
    out = subprocess.run(["ros2", "run", "piezo_analysis", "no_such_tool"], capture_output=True, text=True)
    assert out.returncode != 0 and "No executable 'no_such_tool'" in out.stderr


def test_loop_tools_refuse_an_existing_bag_with_exit_code_2(tmp_path):
    (tmp_path / "bag").mkdir()
    for tool in ("run_loop", "demo"):
        out = subprocess.run(["ros2", "run", "piezo_analysis", tool, "--out", str(tmp_path)],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, (tool, out.stderr)
        assert "exists already" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_experiment_refuses_a_missing_csv_with_exit_code_2(tmp_path):
    out = subprocess.run(["ros2", "run", "piezo_analysis", "experiment", "recording", "--csv",
                          str(tmp_path / "absent.csv"), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no such file" in out.stderr and "Traceback" not in out.stderr
