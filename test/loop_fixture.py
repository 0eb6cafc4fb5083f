# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Shared set-up of the system tests: the five-process loop on its own ROS domain, and its bag."""
import pathlib
import re
import signal
import subprocess
import tempfile
import threading
import time

from piezo_recordings.bag import LoopBag, read_loop_bag
from piezo_bringup.loop_processes import LoopConfig
from piezo_bringup.run_loop import Restart, run

#: The system tests' run: 24 s of trajectory set B on the X axis at rate factor 2, N_k 1000, N_t 7.
SETTINGS = dict(axes=("x",), trajectory_set="b", duration=24.0, database_size=1000, window_size=7,
                rate_factor=2.0, seed=0)


def run_loop_and_read_bag(out: pathlib.Path, restart: Restart | None = None, stop=None, **changes
                          ) -> tuple[LoopBag, dict[str, str]]:
    """Run the loop into ``out`` (on this test process' own domain, conftest.py) and return its
    bag and each process's log.

    ``changes`` override SETTINGS (e.g. stage="unipolar"). Fails with the tail of every log
    if the loop did not finish cleanly (or the restart asked for did not happen). ``stop``:
    a :class:`StopWhenDone` the test sets to end the loop early (every node stopped, the bag
    closed: exit 130, as a Ctrl-C).
    """
    cfg = LoopConfig(bag=str(out / "bag"), **{**SETTINGS, **changes})
    rc = run(cfg, out / "logs", timeout=180.0, quiet=True, restart=restart, stop=stop)
    # Keyed by node: "stage", "recorder", "x/compensator", ...
    logs = {str(p.relative_to(out / "logs").with_suffix("")): p.read_text()
            for p in sorted((out / "logs").rglob("*.log"))}
    restarted = restart is None or restart.state == "restarted"
    clean = rc == 0 or (stop is not None and stop and rc == 128 + stop.signal)
    assert clean and restarted, "\n".join(f"--- {name}\n{text[-2000:]}" for name, text in logs.items())
    return read_loop_bag(out / "bag", "x"), logs


class StopWhenDone:
    """run_loop's stop request set by a test thread instead of a signal (``run(stop=...)``)."""

    def __init__(self):
        self.signal: int | None = None

    def __bool__(self) -> bool:
        return self.signal is not None

    def set(self) -> None:
        self.signal = signal.SIGINT

    def ignore_further(self) -> None:
        """Nothing to take back: no signal handler was installed."""


def ros2(verb: str, sub: str, *args: str) -> str:
    """``ros2 <verb> <sub> --no-daemon ...`` (ros2cli, or the pip stand-in) on this test
    process's domain; its output. No daemon: ros2cli's would outlive the test (one per domain).
    """
    # Into a file, not a pipe (a daemon, had one been spawned, would inherit it and keep it open).
    with tempfile.TemporaryFile("w+") as out:
        subprocess.run(["ros2", verb, sub, "--no-daemon", *args], stdout=out, stderr=subprocess.STDOUT, timeout=60)
        out.seek(0)
        return out.read()


class LoopInThread:
    """The loop run in a thread, for tests that act on it while it runs (`ros2 param set`,
    `ros2 lifecycle set`): :meth:`wait_for` a line in a node's log, act, then :meth:`finish`.

    The loop is long (``duration``, simulated seconds; 150 s of wall time at rate 2) and
    :meth:`finish` stops it a few databases after the test has acted: the `ros2` calls took
    9-14 s on an idle machine and 32-112 s beside a second clone's `make test`, and a loop of
    a fixed length ended before them.
    """

    def __init__(self, out: pathlib.Path, duration: float = 300.0, **changes):
        self.out, self._result = out, {}
        self._stop = StopWhenDone()
        self._thread = threading.Thread(target=lambda: self._result.update(
            run=run_loop_and_read_bag(out, stop=self._stop, duration=duration, **changes)))
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wait_for(self, node: str, pattern: str, timeout: float = 120.0) -> None:
        """Block until ``node``'s log (e.g. "x/compensator") matches ``pattern``; fail if the loop ended first."""
        log = self.out / "logs" / f"{node}.log"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.running:
            if log.exists() and re.search(pattern, log.read_text()):
                return
            time.sleep(0.1)
        raise AssertionError(f"the loop ended or {timeout:.0f} s passed before {pattern!r} in {log}")

    def ros2(self, verb: str, sub: str, *args: str) -> str:
        """:func:`ros2` on this loop's domain (this test process's)."""
        return ros2(verb, sub, *args)

    def databases_seen(self) -> set[int]:
        """The databases the identifier has logged so far. Its log is throttled per kind of
        message (published, held back): not every database is in it, but it goes on with the loop.
        """
        log = self.out / "logs" / "x" / "identifier.log"
        return {int(i) for i in re.findall(r"database (\d+):", log.read_text())} if log.exists() else set()

    def finish(self, more_databases: int = 4, timeout: float = 120.0) -> tuple[LoopBag, dict[str, str]]:
        """Let the loop go on until the identifier has logged ``more_databases`` consecutive
        databases past the last it had logged (samples, not wall seconds: a loaded machine runs
        the loop slower), stop it and return its bag and logs.

        Consecutive: a loaded identifier lags the loop by a database or two, and after a pause
        (a compensator deactivated) those logged late come before a gap in the indices; only the
        run after the newest gap counts (a CI run had stopped two databases after a pause).
        """
        assert self.running, "the loop ended before the test had acted on it"
        last = max(self.databases_seen(), default=-1)
        deadline = time.monotonic() + timeout
        while (self.running and newest_run(self.databases_seen(), last) < more_databases
               and time.monotonic() < deadline):
            time.sleep(0.2)
        assert self.running, "the loop ended before it had gone on after the test's last action"
        self._stop.set()
        self._thread.join()
        assert "run" in self._result, "the loop did not finish (see the assertion above in the thread's output)"
        return self._result["run"]


def newest_run(indices: set[int], last: int) -> int:
    """How many consecutive indices above ``last`` end at the largest of ``indices``."""
    run, top = 0, max(indices, default=last)
    while top - run > last and top - run in indices:
        run += 1
    return run


def run_loop_command(out: pathlib.Path, *args, timeout: float = 180.0) -> pathlib.Path:
    """``ros2 run piezo_bringup run_loop --out OUT --quiet ARGS`` as a user runs it; its bag (asserts exit 0)."""
    from piezo_bringup.node_process import executable_path
    done = subprocess.run([str(executable_path("piezo_bringup", "run_loop")), "--out", str(out), "--quiet",
                           *map(str, args)], capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    return out / "bag"


def diagnose_command(*args, timeout: float = 300.0) -> int:
    """``ros2 run piezo_diagnosis diagnose ARGS`` as a process (the workspace tests depend on no
    package's tests: a test dependency on piezo_diagnosis made colcon run them after its 6 min);
    its exit code, its output printed.
    """
    from piezo_bringup.node_process import executable_path
    done = subprocess.run([str(executable_path("piezo_diagnosis", "diagnose")), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)
    print(done.stdout, done.stderr)
    return done.returncode
