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
