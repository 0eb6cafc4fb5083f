# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Full-ROS users: `ros2 launch piezo_bringup loop.launch.py [bag:=/tmp/run1/bag] [set:=b axes:=x,y,z ...]`.

Starts the same processes with the same parameter files and overrides as
`ros2 run piezo_bringup run_loop` (both read piezo_bringup.loop_processes). Without
``bag:=`` the run gets its own folder in the working directory, as ``ros2 bag record``
does: ``piezo_run_<date>-<time>/bag``; the compensator's handover record and the nodes'
parameter overrides (``params/``) land beside the bag. ``--show-args`` lists every
argument with its meaning and choices.
"""
import dataclasses
import os
import pathlib
import time

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from piezo_bringup.composed import write_description
from piezo_bringup.loop_processes import TRAJECTORY_SETS, LoopConfig, loop_processes, overrides_file

_DEFAULTS = {f.name: f.default for f in dataclasses.fields(LoopConfig)}     # run_loop's too


def _default(name: str) -> str:
    value = _DEFAULTS[name]
    return str(value).lower() if isinstance(value, bool) else str(value)


#: name -> (default, description, choices or None).
ARGUMENTS = {
    "bag": ("", "rosbag2 directory to create (must not exist); empty: piezo_run_<date>-<time>/bag here", None),
    "axes": ("x", "stage axes to run, comma-separated (x, y, z): one planner, compensator and identifier per axis",
             None),
    "set": ("", "trajectory set: a {-3,0,3}, b {-3,-1,0,1,3} (per axis, sensor volts), xyz (3-D points), or a "
            "raster, lissajous or spiral scan of the axes; empty: b for one axis, xyz for several",
            ["", *TRAJECTORY_SETS]),
    "trajectory": ("", "a y_d of your own (CSV t,y at the sample time) every axis tracks instead of the set", None),
    "drive": ("", "a drive x of your own (CSV t,x [V] at the sample time, e.g. next_experiment.csv) sent open loop "
              "to the stage and recorded (no compensator, no identifier)", None),
    "stage_params": ("", "a further parameter file for the simulated stage (e.g. diagnose's sim_params.yaml)", None),
    "dynamics": ("", "dynamics.yaml (diagnose writes it): the compensators invert it with the planners' preview",
                 None),
    "learning": ("false", "set:=raster: the fast axis learns a correction across its lines (with dynamics)",
                 ["true", "false"]),
    "line_rate": ("0.0", "set:=raster: lines per second (0.1-200); 0: scan_raster.yaml's", None),
    "duration": (_default("duration"), "simulated seconds of trajectory", None),
    "database_size": (_default("database_size"), "N_k, samples per database", None),
    "window_size": (_default("window_size"), "N_t, databases per identification", None),
    "rate_factor": (_default("rate_factor"), "simulated seconds per wall second (1 = real time)", None),
    "chunk_size": ("", "samples per message; empty: 10 for one axis, 50 for several", None),
    "sample_time": (_default("sample_time"), "T_s of every node and the stage [s]", None),
    "seed": (_default("seed"), "seed of the trajectory's dwells and order and of the stage's noise", None),
    "stage": (_default("stage"), "simulated stage: bipolar (+-7.5 V, sensor volts) or unipolar (-1 ... 7.5 V, "
              "sensor um)", ["bipolar", "unipolar"]),
    "initial_weights": (_default("initial_weights"), "weights file the compensators start compensated from; empty: "
                        "nominal gain", None),
    "coupling": (_default("coupling"), "the stage's cross-coupling between axes (piezo_sim config/stage_coupled.yaml)",
                 ["true", "false"]),
    "composed": (_default("composed"), "every node in one process on one executor (piezo_bringup loop_process)",
                 ["true", "false"]),
}


def _nodes(context):
    value = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
    if not value["bag"]:
        value["bag"] = os.path.abspath(os.path.join(f"piezo_run_{time.strftime('%Y%m%d-%H%M%S')}", "bag"))
    several = "," in value["axes"]
    trajectory_set = value["set"].lower() or ("xyz" if several else "b")
    cfg = LoopConfig(bag=value["bag"], axes=value["axes"], trajectory_set=trajectory_set,
                     trajectory_file=os.path.abspath(value["trajectory"]) if value["trajectory"] else "",
                     drive_file=os.path.abspath(value["drive"]) if value["drive"] else "",
                     stage_params=os.path.abspath(value["stage_params"]) if value["stage_params"] else "",
                     dynamics_file=os.path.abspath(value["dynamics"]) if value["dynamics"] else "",
                     learning=value["learning"].lower() == "true",
                     line_rate=float(value["line_rate"]),
                     duration=float(value["duration"]), database_size=int(value["database_size"]),
                     window_size=int(value["window_size"]), rate_factor=float(value["rate_factor"]),
                     chunk_size=int(value["chunk_size"] or (50 if several else 10)), seed=int(value["seed"]),
                     sample_time=float(value["sample_time"]), stage=value["stage"],
                     initial_weights=value["initial_weights"], coupling=value["coupling"].lower() == "true",
                     composed=value["composed"].lower() == "true")
    params_dir = pathlib.Path(cfg.bag).parent / "params"
    if cfg.composed:
        description = write_description(loop_processes(cfg), params_dir / "loop.yaml")
        # (no name: a node-name remap would rename every node of the process)
        return [Node(package="piezo_bringup", executable="loop_process", output="screen",
                     arguments=[str(description)])]
    nodes = []
    for p in loop_processes(cfg):
        files = [os.path.join(get_package_share_directory(pkg), "config", name) for pkg, name in p.params_files]
        nodes.append(Node(package=p.package, executable=p.executable, name=p.node_name, namespace=p.namespace,
                          output="screen",
                          # Our own file, not a dict: launch_ros writes a dict with yaml.dump, which
                          # leaves axis y unquoted, and rcl reads it as a boolean.
                          parameters=[*files, overrides_file(p, params_dir)]))
    return nodes


def generate_launch_description():
    return LaunchDescription([*(DeclareLaunchArgument(k, default_value=default, description=description,
                                                      **({"choices": choices} if choices else {}))
                                for k, (default, description, choices) in ARGUMENTS.items()),
                              OpaqueFunction(function=_nodes)])
