# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The nodes' executor, chosen by PIEZO_EXECUTOR (node_support.make_executor)."""
import pytest

from piezo_hysteresis import ModelError
from piezo_ros.node_support import EXECUTOR_VARIABLE, make_executor


def test_the_default_is_rclpys_single_threaded_executor(monkeypatch):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    rclpy.init()                          # an executor needs a context
    try:
        monkeypatch.delenv(EXECUTOR_VARIABLE, raising=False)
        assert isinstance(make_executor(), SingleThreadedExecutor)
        monkeypatch.setenv(EXECUTOR_VARIABLE, "single")
        assert isinstance(make_executor(), SingleThreadedExecutor)
    finally:
        rclpy.shutdown()


def test_an_unknown_executor_is_a_clear_error(monkeypatch):
    monkeypatch.setenv(EXECUTOR_VARIABLE, "multi")
    with pytest.raises(ModelError, match="PIEZO_EXECUTOR='multi': choose single or events"):
        make_executor()


#: A node with a 50 ms timer under run_node, which sends itself SIGINT (or SIGTERM) at its
#: third tick: run_node stops between callbacks, destroys the node and returns 0.
_TIMER_PROBE = """
import os, signal, sys
import rclpy
from rclpy.node import Node
from piezo_ros.node_support import run_node
ticks = []
class Probe(Node):
    def __init__(self):
        super().__init__("timer_probe")
        self.create_timer(0.05, self.tick)
    def tick(self):
        ticks.append(1)
        if len(ticks) == 3:
            os.kill(os.getpid(), getattr(signal, sys.argv[1]))
    def destroy_node(self):
        print("destroyed with the context", "valid" if rclpy.ok() else "shut down")
        return super().destroy_node()
rc = run_node(Probe, "probe")
print("ticks", len(ticks), "rc", rc)
"""


@pytest.mark.parametrize("kind", ["single", "events"])
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_run_node_calls_timers_and_stops_on_a_signal_under_either_executor(kind, signame):
    """rclpy 7.1's EventsExecutor.spin() never calls a timer, so run_node spins by spin_once;
    a signal stops the spin between callbacks, and the node is destroyed while its context
    is still valid (a callback cannot publish into a shut-down context). In a child process,
    so that a spin that never ends fails the test instead of hanging it.
    """
    import os
    import subprocess
    import sys

    env = {**os.environ, EXECUTOR_VARIABLE: kind}
    try:
        done = subprocess.run([sys.executable, "-c", _TIMER_PROBE, signame], env=env, capture_output=True,
                              text=True, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{kind}: the spin did not end within 30 s (no timer fired, or the signal did not stop it)")
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    lines = done.stdout.splitlines()
    assert lines[-2] == "destroyed with the context valid"
    assert lines[-1].split()[:2] == ["ticks", "3"] and lines[-1].endswith("rc 0"), done.stdout
