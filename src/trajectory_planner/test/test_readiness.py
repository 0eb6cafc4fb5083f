# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The readiness handshake: a node announces on /loop_ready once its endpoints are matched,
and the planner holds sample 0 until it has heard every node it waits for.
"""
import time

import pytest

from piezo_ros.testing import isolate_ros, ros_context

isolate_ros()

import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import String  # noqa: E402

import trajectory_planner.planner_node as planner_node  # noqa: E402
from piezo_hysteresis import ModelError  # noqa: E402
from piezo_msgs.msg import SampleChunk  # noqa: E402
from piezo_ros import qos  # noqa: E402
from piezo_ros.peers import READY_TOPIC, ReadyAnnouncer  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


def spin_until(nodes, condition, timeout=10.0):
    executor = rclpy.executors.SingleThreadedExecutor()
    for n in nodes:
        executor.add_node(n)
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    for n in nodes:
        executor.remove_node(n)
    return condition()


def test_a_node_announces_once_its_endpoint_is_matched():
    node = rclpy.create_node("announcing")
    node.create_publisher(SampleChunk, "rt/command", qos.stream())
    heard = []
    listener = rclpy.create_node("listener")
    listener.create_subscription(String, READY_TOPIC, lambda m: heard.append(m.data), qos.latched())
    announcer = ReadyAnnouncer(node, ["rt/command:1"])
    assert not spin_until([node, listener], lambda: announcer.ready, timeout=1.0)   # no reader yet
    assert not heard
    reader = rclpy.create_node("reader")
    reader.create_subscription(SampleChunk, "rt/command", lambda m: None, qos.stream())
    assert spin_until([node, listener, reader], lambda: heard == ["/announcing"])
    for n in (node, listener, reader):
        n.destroy_node()


@pytest.mark.parametrize("entries, message", [(["rt/none:1"], "no endpoint"), (["rt/command"], "topic:count")])
def test_bad_ready_when_is_a_clear_error(entries, message):
    node = rclpy.create_node("bad_ready")
    node.create_publisher(SampleChunk, "rt/command", qos.stream())
    with pytest.raises(ModelError, match=message):
        ReadyAnnouncer(node, entries)
    node.destroy_node()


def test_the_planner_waits_for_every_node_it_is_told_to(monkeypatch):
    planner = planner_node.PlannerNode(parameter_overrides=[
        Parameter("duration", value=1.0), Parameter("start_when", value=["desired:0", "ready:a", "ready:b"]),
        Parameter("resume", value=False)])
    a = rclpy.create_node("a")
    ReadyAnnouncer(a, [])
    assert spin_until([planner, a], lambda: "/a" in planner.heard_ready)
    planner._tick()
    assert not planner.pacer.started                     # b has not announced
    b = rclpy.create_node("b")
    ReadyAnnouncer(b, [])
    assert spin_until([planner, b], lambda: "/b" in planner.heard_ready)
    planner._tick()
    assert planner.pacer.started
    for n in (planner, a, b):
        n.destroy_node()
