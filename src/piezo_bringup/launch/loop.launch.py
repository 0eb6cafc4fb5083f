# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Full-ROS users: `ros2 launch piezo_bringup loop.launch.py [bag:=/tmp/run1/bag] [set:=b axes:=x,y,z ...]`.

Starts the same processes with the same parameter files and overrides as
`ros2 run piezo_bringup run_loop` (both read piezo_bringup.loop_processes). Without
``bag:=`` the run gets its own folder in the working directory, as ``ros2 bag record``
does: ``piezo_run_<date>-<time>/bag`` (the compensator's handover record lands beside it).
"""
import os
import pathlib
import time

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from piezo_bringup.loop_processes import LoopConfig, loop_processes, overrides_file

ARGUMENTS = {"bag": "", "axes": "x", "set": "", "duration": "60.0", "database_size": "1000",
             "window_size": "7", "rate_factor": "1.0", "chunk_size": "", "sample_time": "0.001", "seed": "0",
             "stage": "bipolar", "initial_weights": "", "coupling": "false"}


def _nodes(context):
    value = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
    if not value["bag"]:
        value["bag"] = os.path.abspath(os.path.join(f"piezo_run_{time.strftime('%Y%m%d-%H%M%S')}", "bag"))
    several = "," in value["axes"]
    trajectory_set = value["set"].lower() or ("xyz" if several else "b")
    cfg = LoopConfig(bag=value["bag"], axes=value["axes"], trajectory_set=trajectory_set,
                     duration=float(value["duration"]), database_size=int(value["database_size"]),
                     window_size=int(value["window_size"]), rate_factor=float(value["rate_factor"]),
                     chunk_size=int(value["chunk_size"] or (50 if several else 10)), seed=int(value["seed"]),
                     sample_time=float(value["sample_time"]), stage=value["stage"],
                     initial_weights=value["initial_weights"], coupling=value["coupling"].lower() == "true")
    nodes = []
    for p in loop_processes(cfg):
        files = [os.path.join(get_package_share_directory(pkg), "config", name) for pkg, name in p.params_files]
        nodes.append(Node(package=p.package, executable=p.executable, name=p.node_name, namespace=p.namespace,
                          output="screen",
                          # Our own file, not a dict: launch_ros writes a dict with yaml.dump, which
                          # leaves axis y unquoted, and rcl reads it as a boolean.
                          parameters=[*files, pathlib.Path(overrides_file(p.parameters))]))
    return nodes


def generate_launch_description():
    return LaunchDescription([*(DeclareLaunchArgument(k, default_value=v) for k, v in ARGUMENTS.items()),
                              OpaqueFunction(function=_nodes)])
