# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_bringup loop_process FILE`: the nodes of a loop in one process, on one executor.

As ROS users compose nodes: the stage, the recorder and per axis the identifier, the
compensator and the planner -- the same node classes, names, namespaces and parameters as
the separate processes (``run_loop --composed``, ``loop.launch.py composed:=true``) -- in
one process that spins them on one executor (``PIEZO_EXECUTOR``). No message crosses a
process: the middleware hands them over in memory, and the per-process costs (an
interpreter, a DDS participant, a wait set) are paid once. ``FILE`` describes the processes
(:func:`write_description`); each node's parameters are read from its shipped files the way
rcl reads them (:func:`piezo_experiments.params_files.read_parameters`), then the run's own.

The process ends when the recorder has closed the bag (after every axis' final sample, or a
Ctrl-C / SIGTERM): the recorder drains, then every node is destroyed, the recorder last.
"""
from __future__ import annotations

import pathlib
import sys

import yaml

#: (package, executable) -> "module:class" of the node it runs.
NODE_CLASSES = {
    ("piezo_sim", "stage"): "piezo_sim.stage_node:StageNode",
    ("piezo_identifier", "identifier"): "piezo_identifier.identifier_node:IdentifierNode",
    ("piezo_compensator", "compensator"): "piezo_compensator.compensator_node:CompensatorNode",
    ("trajectory_planner", "planner"): "trajectory_planner.planner_node:PlannerNode",
    ("piezo_recorder", "recorder"): "piezo_recorder.recorder_node:RecorderNode",
}


def write_description(processes, path) -> pathlib.Path:
    """The loop's processes (loop_processes.Process) as the file ``loop_process`` reads."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({"nodes": [
        {"name": p.name, "package": p.package, "executable": p.executable, "namespace": p.namespace,
         "params_files": [list(f) for f in p.params_files], "parameters": p.parameters} for p in processes]}))
    return path


def node_factories(description: dict) -> list:
    """One ``factory()`` per node of the description, in its order (the start order)."""
    import importlib

    from rclpy.parameter import Parameter

    from piezo_experiments.params_files import read_parameters
    factories = []
    for entry in description["nodes"]:
        module, _, cls = NODE_CLASSES[(entry["package"], entry["executable"])].partition(":")
        node_class = getattr(importlib.import_module(module), cls)
        values = read_parameters("/" + entry["name"], [tuple(f) for f in entry["params_files"]])
        values.update(entry["parameters"])
        overrides = [Parameter(k, value=v) for k, v in values.items()]

        def factory(node_class=node_class, namespace=entry["namespace"], overrides=overrides):
            return node_class(namespace=namespace, parameter_overrides=overrides)
        factories.append((entry["name"], factory))
    return factories


def _spin(nodes: dict, executor, stopping) -> None:
    from piezo_ros.node_support import spin_once
    from piezo_recorder.recorder_node import DRAIN_AFTER_FINAL_S, DRAIN_AFTER_SIGNAL_S
    recorder = nodes.get("recorder")
    while not stopping() and not (recorder is not None and recorder.stop_requested):
        spin_once(executor, 0.05)
    if recorder is not None:
        recorder.drain(executor, DRAIN_AFTER_SIGNAL_S if stopping() else DRAIN_AFTER_FINAL_S)


def main(argv=None) -> int:
    from piezo_ros.node_support import run_nodes
    args = list(sys.argv[1:] if argv is None else argv)
    args = args[:args.index("--ros-args")] if "--ros-args" in args else args    # (ROS' own: for rclpy)
    if len(args) != 1 or not pathlib.Path(args[0]).is_file():
        print("usage: loop_process FILE (a loop description: piezo_bringup.composed.write_description)",
              file=sys.stderr)
        return 2
    description = yaml.safe_load(pathlib.Path(args[0]).read_text())
    factories = node_factories(description)
    # The recorder first, so that it is destroyed last: the bag closes after every other node stopped.
    factories.sort(key=lambda entry: entry[0] != "recorder")
    return run_nodes(factories, "loop_process", spin=_spin)
