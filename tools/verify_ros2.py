#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`make verify-ros2`: the project with the real ROS 2 command-line tools (ros2cli, launch).

Where ros2cli and launch_ros are installed (a full ROS 2 Jazzy, or built from source into
the venv), runs what a user with them would: ``ros2 pkg executables``; every node under
``ros2 run`` stopped by Ctrl-C (SIGINT to the terminal's process group) and by SIGKILL to
the group; ``run_loop``; the restart tests (compensator, identifier, stage, planner) and
``ros2 param set`` in a running loop;
``ros2 launch piezo_bringup loop.launch.py`` on axes x, y and z. After each: no node of
the project is left running. Prints one line per check and exits 1 if any failed. Where
the real tools are not installed it says so and exits 0 (the minimal stand-in of
tools/pip-ros2 is covered by ``make test``).
"""
from __future__ import annotations

import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
NODES = [("piezo_sim", "stage"), ("piezo_identifier", "identifier"), ("piezo_compensator", "compensator"),
         ("trajectory_planner", "planner"), ("piezo_recorder", "recorder")]
#: Trials of Ctrl-C at random moments, each of run_loop and of ros2 launch (test_interrupts.py).
INTERRUPTS = 12
OURS = ("lib/piezo_sim/", "lib/piezo_identifier/", "lib/piezo_compensator/", "lib/trajectory_planner/",
        "lib/piezo_recorder/recorder")


def real_tools() -> str | None:
    """Why the real tools are not there, or None."""
    ros2 = shutil.which("ros2")
    if ros2 is None:
        return "no ros2 on PATH"
    if "pip-ros2" in ros2:
        return f"ros2 is the minimal stand-in ({ros2})"
    try:
        import launch_ros  # noqa: F401
        import ros2lifecycle  # noqa: F401  (test_lifecycle.py calls ros2 lifecycle)
        import ros2run  # noqa: F401
    except ImportError as exc:
        return f"{exc.name} is not importable"
    return None


def leftovers() -> list[str]:
    """Processes of this workspace's nodes still running (those of other clones do not count)."""
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
    return [line.strip() for line in out.splitlines()
            if any(k in line for k in OURS) and str(ROOT / "install") in line]


def wait_gone(seconds: float = 10.0) -> list[str]:
    deadline = time.monotonic() + seconds
    while (left := leftovers()) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def start(cmd, log: pathlib.Path, env=None) -> subprocess.Popen:
    """In a new session, as a terminal would run it (Ctrl-C reaches the whole group)."""
    return subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True,
                            env=env, cwd=log.parent)


def wait_for(log: pathlib.Path, text: str, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if text in log.read_text(errors="replace"):
            return True
        time.sleep(0.2)
    return False


def check_ros2_run(package: str, executable: str, sig: int, work: pathlib.Path) -> tuple[bool, str]:
    log = work / f"run_{executable}_{signal.Signals(sig).name}.log"
    args = ["-p", f"output:={work / f'bag_{executable}_{sig}'}"] if executable == "recorder" else []
    p = start(["ros2", "run", package, executable, "--ros-args", *args], log)
    up = wait_for(log, "[INFO]", 30.0)
    os.killpg(p.pid, sig)
    try:
        rc = p.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        rc = p.wait()
        return False, "did not stop within 15 s of the signal"
    left = wait_gone()
    ok = up and not left and (rc == 0 if sig == signal.SIGINT else True)
    return ok, f"up {up}, ros2 exit {rc}, left running: {len(left)}"


def check_run_loop(work: pathlib.Path) -> tuple[bool, str]:
    log = work / "run_loop.log"
    p = start(["ros2", "run", "piezo_bringup", "run_loop", "--out", str(work / "loop"), "--duration", "8",
               "--rate-factor", "2"], log)
    rc = p.wait(timeout=240)
    left = wait_gone()
    return rc == 0 and not left, f"exit {rc}, left running: {len(left)}" + _bag_line(work / "loop" / "bag", "x")


def _bag_line(bag: pathlib.Path, axes: str) -> str:
    try:
        from piezo_recordings.bag import read_loop_bag
        loops = {axis: read_loop_bag(bag, axis) for axis in axes.split(",")}
    except Exception as exc:           # noqa: BLE001 -- reported, not raised: one line per check
        return f"; bag unreadable: {exc}"
    missing = {t.lstrip("/"): int(tr.missing.size) for loop in loops.values() for t, tr in loop.tracks.items()}
    return f"; bag: {sum(next(iter(loops.values())).counts.values())} messages, missing {missing}"


def check_launch(axes: str, work: pathlib.Path, composed: bool = False) -> tuple[bool, str]:
    name = f"launch_{axes.replace(',', '')}{'_composed' if composed else ''}"
    log, bag = work / f"{name}.log", work / name / "bag"
    p = start(["ros2", "launch", "piezo_bringup", "loop.launch.py", f"bag:={bag}", f"axes:={axes}", "duration:=8.0",
               "rate_factor:=2.0", f"composed:={str(composed).lower()}"], log)
    closed = wait_for(log, "closed:", 180.0)
    time.sleep(1.0)
    os.killpg(p.pid, signal.SIGINT)                      # Ctrl-C, as a user ends a launch
    try:
        rc = p.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        rc = p.wait()
    left = wait_gone()
    errors = [line for line in log.read_text(errors="replace").splitlines()
              if "Exception" in line or "Traceback" in line or "process has died" in line]
    detail = f"bag closed {closed}, launch exit {rc}, left running: {len(left)}, errors: {len(errors)}"
    if errors:
        detail += f" (first: {errors[0][:160]})"
    return closed and not left and not errors, detail + (_bag_line(bag, axes) if closed else "")


def check_tests(work: pathlib.Path, name: str, tests: list[str], env: dict | None = None) -> tuple[bool, str]:
    """The system tests ``tests`` under the real tools; their last line (and what failed)."""
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rf", "-s", "-p", "no:cacheprovider", *tests],
                         cwd=ROOT / "test", capture_output=True, text=True, env={**os.environ, **(env or {})})
    (work / f"{name}.log").write_text(run.stdout + run.stderr)
    failed = [line.split()[1] for line in run.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
    last = (run.stdout.strip().splitlines() or ["no output"])[-1] + (f" ({', '.join(failed)})" if failed else "")
    return run.returncode == 0 and not wait_gone(), last


def main() -> int:
    why = real_tools()
    if why is not None:
        print(f"verify-ros2: the real ros2cli and launch are not installed here ({why}): nothing verified. "
              "Install them (a full ROS 2 Jazzy, or docs/ros.md: built from source) and run it again.")
        return 0
    if leftovers():
        print("verify-ros2: nodes of this project are already running; stop them first:\n  " + "\n  ".join(leftovers()))
        return 1
    from piezo_ros.testing import isolate_ros
    isolate_ros()                     # a domain of its own, free on this machine
    work = pathlib.Path(tempfile.mkdtemp(prefix="verify-ros2-"))
    checks = [("ros2 pkg executables lists every node",
               lambda: (all(f"{p} {e}" in subprocess.run(["ros2", "pkg", "executables"], capture_output=True,
                                                          text=True).stdout for p, e in NODES), ""))]
    for package, executable in NODES:
        for sig in (signal.SIGINT, signal.SIGKILL):
            checks.append((f"ros2 run {package} {executable}, {signal.Signals(sig).name} to the group",
                           lambda p=package, e=executable, s=sig: check_ros2_run(p, e, s, work)))
    checks.append(("ros2 run piezo_bringup run_loop (8 s at rate 2)", lambda: check_run_loop(work)))
    checks.append(("restart tests (compensator, identifier, stage, planner SIGKILLed mid-run), ros2 param set, "
                   "ros2 lifecycle", lambda: check_tests(work, "restart_tests", [
                       "test_compensator_restart.py", "test_identifier_restart.py", "test_stage_planner_restart.py",
                       "test_live_parameters.py", "test_lifecycle.py"])))
    checks.append((f"Ctrl-C at random moments: {INTERRUPTS} of run_loop and {INTERRUPTS} of ros2 launch, every third "
                   "under load", lambda: check_tests(work, "interrupts", ["test_interrupts.py"],
                                                    {"PIEZO_INTERRUPTS": str(INTERRUPTS)})))
    for axes in ("x", "y", "z", "x,y,z"):
        checks.append((f"ros2 launch piezo_bringup loop.launch.py axes:={axes}", lambda a=axes: check_launch(a, work)))
    checks.append(("ros2 launch piezo_bringup loop.launch.py axes:=x,y,z composed:=true",
                   lambda: check_launch("x,y,z", work, composed=True)))
    failed = 0
    print(f"verify-ros2 with {shutil.which('ros2')} (logs in {work}):", flush=True)
    for name, check in checks:
        t0 = time.monotonic()
        ok, detail = check()
        failed += not ok
        print(f"  {'PASS' if ok else 'FAIL'}  {name} ({time.monotonic() - t0:.0f} s){': ' + detail if detail else ''}",
              flush=True)
    print(f"verify-ros2: {len(checks) - failed} of {len(checks)} checks passed")
    # No ros2 daemon left behind (the tests call ros2cli with --no-daemon; this stops any other).
    subprocess.run(["ros2", "daemon", "stop"], capture_output=True, text=True, timeout=60)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
