# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 param list/get/dump` through the nodes' real parameter services, each node started alone.

``ros2 param dump`` lists a node's parameters and then gets them all in one request; rclpy's
get-parameters service answers nothing when one requested name is unset, so a parameter
declared without a value (an empty list, which has no ROS type of its own) left the dump
empty: ``ros__parameters: {}``. Here a client in the same process does what ros2param does.
"""
import os
import threading

import pytest

from piezo_ros.testing import isolate_ros

isolate_ros()

import rclpy  # noqa: E402
from rcl_interfaces.msg import ParameterType  # noqa: E402
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    executor = MultiThreadedExecutor(num_threads=2)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    yield executor
    executor.shutdown()
    rclpy.shutdown()


def _call(client, request, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout), f"{client.srv_name} not offered"
    future = client.call_async(request)
    event = threading.Event()
    future.add_done_callback(lambda _f: event.set())
    assert event.wait(timeout), f"{client.srv_name} did not answer"
    return future.result()


def _make(name, tmp_path):
    if name == "compensator":
        from piezo_compensator.compensator_node import CompensatorNode
        return CompensatorNode()
    if name == "identifier":
        from piezo_identifier.identifier_node import IdentifierNode
        return IdentifierNode()
    if name == "stage":
        from piezo_sim.stage_node import StageNode
        return StageNode()
    if name == "planner":
        from trajectory_planner.planner_node import PlannerNode
        return PlannerNode(parameter_overrides=[Parameter("exit_when_done", value=False)])
    from piezo_recorder.recorder_node import RecorderNode
    return RecorderNode(parameter_overrides=[Parameter("output", value=str(tmp_path / "bag"))])


@pytest.mark.parametrize("name", ["compensator", "identifier", "stage", "planner", "recorder"])
def test_every_parameter_is_listed_and_answered(ros, name, tmp_path):
    node = _make(name, tmp_path)
    ros.add_node(node)
    client = rclpy.create_node(f"param_client_{name}_{os.getpid()}")
    ros.add_node(client)
    try:
        listed = _call(client.create_client(ListParameters, f"/{name}/list_parameters"),
                       ListParameters.Request()).result.names
        assert {"use_sim_time", *(s for s in ("ready_when",) if name != "planner")} <= set(listed)
        got = _call(client.create_client(GetParameters, f"/{name}/get_parameters"),
                    GetParameters.Request(names=list(listed))).values
        assert len(got) == len(listed), "the dump would be empty: a parameter is unset"
        unset = [n for n, v in zip(listed, got) if v.type == ParameterType.PARAMETER_NOT_SET]
        assert not unset
        values = dict(zip(listed, got))
        empty_lists = [n for n in ("ready_when", "stop_on_final") if n in values]
        for n in empty_lists:                      # declared empty: a string array, []
            assert values[n].type == ParameterType.PARAMETER_STRING_ARRAY and list(values[n].string_array_value) == []
        # A fixed parameter stays fixed, whether declared read-only or (an empty list) held by a callback.
        setter = client.create_client(SetParameters, f"/{name}/set_parameters")
        for n in empty_lists:
            result = _call(setter, SetParameters.Request(
                parameters=[Parameter(n, Parameter.Type.STRING_ARRAY, ["/x/command:1"]).to_parameter_msg()]))
            assert not result.results[0].successful and "fixed" in result.results[0].reason
    finally:
        ros.remove_node(client)
        ros.remove_node(node)
        client.destroy_node()
        node.destroy_node()
