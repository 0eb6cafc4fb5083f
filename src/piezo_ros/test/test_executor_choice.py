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


#: A node with a 50 ms timer, spun by spin_executor until its third tick shuts rclpy down.
_TIMER_PROBE = """
import rclpy
from rclpy.executors import ExternalShutdownException
from piezo_ros.node_support import make_executor, spin_executor
rclpy.init()
executor = make_executor()
node = rclpy.create_node("timer_probe")
ticks = []
def tick():
    ticks.append(1)
    if len(ticks) == 3:
        rclpy.try_shutdown()
node.create_timer(0.05, tick)
executor.add_node(node)
try:
    spin_executor(executor)
except ExternalShutdownException:
    pass
print("ticks", len(ticks))
"""


@pytest.mark.parametrize("kind", ["single", "events"])
def test_spin_executor_calls_timers_under_either_executor(kind):
    """rclpy 7.1's EventsExecutor.spin() never calls a timer, nor returns on shutdown (which
    then waits for it); spin_executor must do both under either executor. In a child
    process, so that a spin that never ends fails the test instead of hanging it.
    """
    import os
    import subprocess
    import sys

    env = {**os.environ, EXECUTOR_VARIABLE: kind}
    try:
        done = subprocess.run([sys.executable, "-c", _TIMER_PROBE], env=env, capture_output=True, text=True,
                              timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{kind}: the spin did not end within 30 s (no timer fired, or shutdown did not stop it)")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-2:] == ["ticks", "3"], done.stdout + done.stderr
