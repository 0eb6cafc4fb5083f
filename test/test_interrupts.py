# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C at random moments of a run: while it starts, while data flows, while it closes.

Each trial starts ``run_loop`` (every second one ``--composed``: the nodes in one process; and,
where the real launch is installed, ``ros2 launch``) as a terminal does, in a session of its
own, and sends SIGINT to its process group at a moment drawn at random (seeded) over its
start-up, its run and its end; some trials beside two busy processes. Each must end with
exit 0 (stopped cleanly, or finished first), print no traceback anywhere (its output, every
node's log), leave the bag absent (stopped before the recorder made it) or closed and
readable, and leave no process or temporary file behind.

One moment is not ours: a Ctrl-C in the first few tenths of a second of ``ros2 launch``
reaches ros2cli while Python imports it, before launch has read our launch file (the same
traceback ends ``ros2 topic list`` there). Such a trial is told apart -- the traceback
runs from ros2cli's own ``import`` and nothing of the run was made -- and reported, not
counted as ours.

``make test`` runs a few trials; ``make interrupts`` (and ``make verify-ros2`` with the real
tools) runs PIEZO_INTERRUPTS of each kind, 24 by default there.
"""
import os
import pathlib
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from piezo_bringup.node_process import executable_path

ROOT = pathlib.Path(__file__).resolve().parents[1]
TRIALS = int(os.environ.get("PIEZO_INTERRUPTS", "4"))
#: run_loop: 4 simulated s at rate 2 after about 4-6 s of start-up on these machines; the
#: moments are drawn over all of it and a little beyond.
RUN_ARGS = ["--duration", "4", "--rate-factor", "2"]
LATEST_S = 10.0
BAD = ("Traceback", "KeyboardInterrupt", "Exception", "RCLError", "escalating to SIG", "process has died")
OURS = ("lib/piezo_sim/", "lib/piezo_identifier/", "lib/piezo_compensator/", "lib/trajectory_planner/",
        "lib/piezo_recorder/", "lib/piezo_bringup/")


def _leftovers() -> list[str]:
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
    return [line.strip() for line in out.splitlines() if any(k in line for k in OURS) and str(ROOT / "install") in line]


def _busy(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def _real_launch() -> bool:
    ros2 = shutil.which("ros2")
    try:
        import launch_ros  # noqa: F401
    except ImportError:
        return False
    return ros2 is not None and "pip-ros2" not in ros2


def _command(kind: str, out: pathlib.Path, composed: bool = False) -> list[str]:
    if kind == "run_loop":
        return [str(executable_path("piezo_bringup", "run_loop")), "--out", str(out), *RUN_ARGS,
                *(["--composed"] if composed else [])]
    return ["ros2", "launch", "piezo_bringup", "loop.launch.py", f"bag:={out / 'bag'}", "duration:=4.0",
            "rate_factor:=2.0"]


def _ros2cli_starting(output: str, out: pathlib.Path) -> bool:
    """Whether the Ctrl-C hit ros2cli's own start-up: one traceback from the ``ros2`` script
    ending in KeyboardInterrupt, no frame of ours in it (seen: ros2cli importing rclpy and
    yaml, building its argument parser, loading its command extensions), and the launch file
    (which makes the run's folder) never ran.
    """
    lines = output.strip().splitlines()
    frames = [line.strip() for line in lines if line.strip().startswith('File "')]
    ours = ("piezo",)
    return (not out.exists() and len(lines) >= 3 and lines[0].startswith("Traceback")
            and lines[-1] == "KeyboardInterrupt" and output.count("Traceback") == 1 and bool(frames)
            and frames[0].endswith("in <module>") and "/bin/ros2" in frames[0]
            and not any(word in frame.split('"')[1] for frame in frames[1:] for word in ours))


def _status_lost_by_launch(line: str, output: str) -> bool:
    """Whether ``line`` is launch reporting a node "died with exit code 255" only because its
    asyncio child watcher found the pid already reaped: CPython 3.10/3.11 logs "Unknown child
    process pid N, will report returncode 255" for it (seen once in 12 trials under load with
    the real launch; the node had stopped on the SIGINT like the others).
    """
    found = re.search(r"process has died \[pid (\d+), exit code 255", line)
    return bool(found) and f"Unknown child process pid {found.group(1)}, will report returncode 255" in output


def _trial(kind: str, out: pathlib.Path, after: float, load: int, composed: bool = False) -> tuple[list[str], str]:
    """One interrupted run; the problems seen (empty: all well), and a note on what went wrong
    upstream of us (a Ctrl-C that reached ros2cli before anything of ours ran, launch losing a
    node's exit status; "" otherwise).
    """
    busy = _busy(load)
    temp_before = set(os.listdir(tempfile.gettempdir()))
    try:
        with open(out.parent / f"{out.name}.out", "w") as log:
            p = subprocess.Popen(_command(kind, out, composed), stdout=log, stderr=subprocess.STDOUT,
                                 start_new_session=True)
            time.sleep(after)
            os.killpg(p.pid, signal.SIGINT)                       # Ctrl-C in its terminal
            try:
                rc = p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                return ["still running 30 s after the Ctrl-C"], ""
    finally:
        for b in busy:
            b.kill()
            b.wait()
    problems = []
    deadline = time.monotonic() + 10.0
    while (left := _leftovers()) and time.monotonic() < deadline:
        time.sleep(0.2)
    if left:
        problems.append(f"{len(left)} processes left: {left[:2]}")
        for line in left:
            os.kill(int(line.split()[0]), signal.SIGKILL)
    if rc != 0:
        problems.append(f"exit {rc}")
    texts = [(out.parent / f"{out.name}.out").read_text(errors="replace")]
    if kind == "launch" and problems == [f"exit {rc}"] and _ros2cli_starting(texts[0], out):
        return [], "ros2cli itself interrupted while starting (before launch read the launch file)"
    texts += [f.read_text(errors="replace") for f in out.rglob("*.log")]
    bad = [line for text in texts for line in text.splitlines() if any(b in line for b in BAD)]
    note = ""
    if kind == "launch" and bad and all(_status_lost_by_launch(line, texts[0]) for line in bad):
        # (the node's own log and the bag are still checked: only launch's report of it is not ours)
        bad, note = [], "launch's asyncio lost a node's exit status (CPython's child-watcher race, upstream)"
        if problems == [f"exit {rc}"]:
            problems = []
    if bad:
        problems.append(f"{len(bad)} error lines, first: {bad[0][:200]}")
    bag = out / "bag"
    if bag.exists():
        if not (bag / "metadata.yaml").is_file():
            problems.append("the bag was not closed")
        else:
            from piezo_recordings.bag import read_loop_bag
            try:
                read_loop_bag(bag, "x")
            except Exception as exc:       # noqa: BLE001 -- reported as the trial's problem
                problems.append(f"the bag is not readable: {exc}")
    new_temp = [n for n in set(os.listdir(tempfile.gettempdir())) - temp_before if n.startswith("piezo")]
    if new_temp:
        problems.append(f"temporary files left: {new_temp}")
    return problems, note


@pytest.mark.parametrize("kind", ["run_loop", "launch"])
def test_ctrl_c_at_random_moments_leaves_nothing_behind(kind, tmp_path):
    if kind == "launch" and not _real_launch():
        pytest.skip("ros2 launch is not installed here (the real launch: make verify-ros2)")
    rng = random.Random(f"{kind}-{TRIALS}")
    failures, upstream = [], 0
    for i in range(TRIALS):
        after = rng.uniform(0.0, LATEST_S)
        load = 2 if i % 3 == 2 else 0                              # every third trial beside two busy processes
        composed = kind == "run_loop" and i % 2 == 1               # every second run_loop trial composed
        problems, note = _trial(kind, tmp_path / f"trial_{i:02d}", after, load, composed)
        upstream += bool(note) and not problems
        print(f"{kind}{' --composed' if composed else ''} trial {i}: Ctrl-C after {after:.2f} s"
              f"{' under load' if load else ''}: "
              f"{'; '.join(problems) or note or 'clean'}", flush=True)
        if problems:
            failures.append(f"trial {i} ({after:.2f} s{', load' if load else ''}): {'; '.join(problems)}")
    print(f"{kind}: {TRIALS - len(failures) - upstream} clean, {len(failures)} failed, {upstream} upstream (ros2cli's "
          "start-up, or launch losing an exit status)", flush=True)
    assert not failures, "\n".join(failures)
