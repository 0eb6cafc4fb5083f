"""Command-line entry points run through `ros2 run` as a user would (env.sh's minimal ros2 here)."""
import re
import subprocess


def test_demo_runs_and_compensation_wins():
    out = subprocess.run(["ros2", "run", "piezo_analysis", "demo", "--duration", "12"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    m = re.search(r"from database 3 on:\s+uncompensated ([\d.]+)\s+compensated ([\d.]+)", out.stdout)
    assert m, out.stdout
    assert float(m.group(2)) < float(m.group(1)) / 5


def test_ros2_run_reports_unknown_executables():
    out = subprocess.run(["ros2", "run", "piezo_analysis", "no_such_tool"], capture_output=True, text=True)
    assert out.returncode != 0 and "No executable 'no_such_tool'" in out.stderr
