# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The processes of one tracking run, described once for `run_loop` and for `launch/loop.launch.py`."""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import yaml

from piezo_experiments.params_files import MODEL_FILE, variant_files


@dataclass(frozen=True)
class LoopConfig:
    """A tracking run: which axes, which trajectory set, the identifier's N_k and N_t, pacing."""

    bag: str
    axes: tuple = ("x",)             # one planner, compensator and identifier per axis (namespace /<axis>)
    trajectory_set: str = "b"        # "a" = {-3, 0, 3}, "b" = {-3, -1, 0, 1, 3} on each axis; "xyz": 3-D points
    duration: float = 60.0           # simulated seconds
    database_size: int = 1000        # N_k
    window_size: int = 7             # N_t
    rate_factor: float = 1.0
    chunk_size: int = 10
    sample_time: float = 1e-3        # [s] T_s of planner, compensator, identifier and the stage's axes
    seed: int = 0
    stage: str = "bipolar"           # or "unipolar": config/unipolar.yaml for every node, set_<x>_unipolar.yaml
    initial_weights: str = ""        # a weights file the compensator starts compensated from
    coupling: bool = False           # the stage's cross-coupling on (piezo_sim config/stage_coupled.yaml)
    composed: bool = False           # every node in one process on one executor (composed.py)
    # Further identifier parameters; the default keeps the paper's hard window of N_t databases.
    identifier_options: dict = field(default_factory=lambda: {"forgetting_factor": 1.0})


    def __post_init__(self):
        axes = tuple(self.axes.split(",")) if isinstance(self.axes, str) else tuple(self.axes)
        if not axes or len(set(axes)) != len(axes) or any(a not in ("x", "y", "z") for a in axes):
            raise ValueError(f"axes {self.axes!r}: one or more of x, y, z, each once")
        object.__setattr__(self, "axes", axes)
        if self.trajectory_set not in ("a", "b", "xyz"):
            raise ValueError(f"trajectory set {self.trajectory_set!r}: choose a, b or xyz")
        if not 1e-5 <= self.sample_time <= 1.0:
            raise ValueError(f"sample time {self.sample_time!r} s: between 1e-5 and 1 s")
        if self.trajectory_set == "xyz" and self.stage == "unipolar":
            raise ValueError("the 3-D set xyz is in sensor volts of the bipolar stage; use set a or b for unipolar")


@dataclass(frozen=True)
class Process:
    name: str                        # the node's fully qualified name without the leading slash: x/compensator
    package: str
    executable: str
    params_files: tuple              # (package, file under share/<package>/config)
    parameters: dict = field(default_factory=dict)
    namespace: str = "/"

    @property
    def node_name(self) -> str:
        return self.name.rsplit("/", 1)[-1]


def handover_path(cfg: LoopConfig, axis: str) -> str:
    """The compensator's restart handover record of this run and axis (beside the bag)."""
    return f"{cfg.bag}.{axis}.handover"


def stage_state_path(cfg: LoopConfig) -> str:
    """The simulated stage's state record of this run ('{axis}' for each axis; beside the bag)."""
    return f"{cfg.bag}.stage.{{axis}}.state"


def loop_processes(cfg: LoopConfig) -> list[Process]:
    """Stage, identifier, compensator, recorder and planner, in start order."""
    if not cfg.bag:
        # The handover record goes beside the bag: without one it would land in the working directory.
        raise ValueError("no bag path: the recorder needs one, and the handover record goes beside it")
    variant = variant_files(cfg.stage)
    trajectory_file = f"set_{cfg.trajectory_set}{'_unipolar' if cfg.stage == 'unipolar' else ''}.yaml"
    types = {"desired": "SampleChunk", "command": "SampleChunk", "measured": "SampleChunk", "database": "Database",
             "weights": "Weights"}
    recorder_topics = [f"/{a}/{t}:piezo_msgs/msg/{m}" for a in cfg.axes for t, m in types.items()]
    recorder_topics.append("/diagnostics:diagnostic_msgs/msg/DiagnosticArray")
    # The readiness handshake (node_support.ReadyAnnouncer): each node announces on /loop_ready
    # once the peers of its own endpoints are matched (by DDS, seen from its side), and each
    # planner holds sample 0 until it has heard the nodes of its axis, the stage and the
    # recorder, and its own publisher is matched. This replaces a fixed start delay: in one
    # CI run the identifier got database 0 2.3 s late because discovery was still going on.
    stage_ready = [w for a in cfg.axes for w in (f"/{a}/command:1", f"/{a}/measured:2")]
    recorder_ready = [f"/{a}/{t}:1" for a in cfg.axes for t in types]
    coupled = (("piezo_sim", "stage_coupled.yaml"),) if cfg.coupling else ()
    # The sample time is given only when it is not the 1 ms of the nodes' files (model.yaml, planner.yaml,
    # the stage's default), so a user's files keep theirs otherwise.
    ts = {"sample_time": cfg.sample_time} if cfg.sample_time != 1e-3 else {}
    stage_ts = {f"{a}.sample_time_s": cfg.sample_time for a in cfg.axes} if ts else {}
    stage = Process("stage", "piezo_sim", "stage", (("piezo_sim", "stage.yaml"), *variant, *coupled),
                    {"axes": list(cfg.axes), "seed": cfg.seed, "ready_when": stage_ready,
                     "state_file": stage_state_path(cfg), **stage_ts})
    # After the final measured chunks the last databases and their weights are still on their
    # way (the identifiers' solves): 2 s of quiet on the loop's topics ends the recording.
    recorder = Process("recorder", "piezo_recorder", "recorder", (("piezo_recorder", "recorder.yaml"),),
                       {"output": cfg.bag, "topics": recorder_topics,
                        "stop_on_final": [f"/{a}/measured" for a in cfg.axes], "drain_time": 2.0,
                        "ready_when": recorder_ready})
    per_axis = []
    for a in cfg.axes:
        compensator = {"axis": a, "database_size": cfg.database_size, "handover_file": handover_path(cfg, a),
                       "ready_when": [f"/{a}/desired:1", f"/{a}/measured:1", f"/{a}/command:2", f"/{a}/database:2",
                                      f"/{a}/weights:1"],
                       # The simulated stage's time advances only with its commands: a pause in wall
                       # time (a loaded machine) is no pause for its plant, and the sample indices
                       # alone say what was lost. On a real stage the input is held meanwhile and
                       # creep goes on, so the node's default ends the database at such a silence;
                       # here that rule discarded whole databases in CI runs on 2026-12-16.
                       "measurement_timeout": 0.0, **ts}
        if cfg.rate_factor > 1:
            # Faster than real time is a simulation: the compensator holds the sample at which a
            # database's weights are due until they are in, so the run is the offline computation
            # however slow the machine (at rate 2 here the weights came 100-500 samples late).
            compensator["weights_wait"] = 2.0
        if cfg.initial_weights:
            compensator["initial_weights"] = cfg.initial_weights
        identifier = {"axis": a, "window_size": cfg.window_size, **cfg.identifier_options, **ts,
                      "ready_when": [f"/{a}/database:1", f"/{a}/weights:2"]}
        start_when = [f"/{a}/desired:2", f"ready:/{a}/identifier", f"ready:/{a}/compensator", "ready:/stage",
                      "ready:/recorder"]
        planner = {"axis": a, "duration": cfg.duration, "rate_factor": cfg.rate_factor, "chunk_size": cfg.chunk_size,
                   "seed": cfg.seed, "start_when": start_when, "start_delay": 0.0, **ts}
        per_axis.append([
            Process(f"{a}/identifier", "piezo_identifier", "identifier",
                    (("piezo_identifier", "identifier.yaml"), MODEL_FILE, *variant), identifier, f"/{a}"),
            Process(f"{a}/compensator", "piezo_compensator", "compensator",
                    (("piezo_compensator", "compensator.yaml"), MODEL_FILE, *variant), compensator, f"/{a}"),
            Process(f"{a}/planner", "trajectory_planner", "planner",
                    (("trajectory_planner", "planner.yaml"), ("trajectory_planner", trajectory_file)), planner,
                    f"/{a}")])
    # Start order: stage, identifiers, compensators, recorder, planners (the planners start the run).
    return [stage, *(axis[0] for axis in per_axis), *(axis[1] for axis in per_axis), recorder,
            *(axis[2] for axis in per_axis)]


def ros_value(value) -> str:
    """A parameter value in the `-p name:=value` syntax (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"   # quoted: a bare y would be read as a boolean
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(f"'{v}'" if isinstance(v, str) else repr(v) for v in value) + "]"
    return repr(value)


class _QuotedStrings(yaml.SafeDumper):
    """Every string single-quoted: rcl reads a bare ``y`` (the axis) as a boolean."""


def _mapping(dumper, data):
    """Keys plain (as rcl's own files write them), values through the quoting representer."""
    items = [(dumper.represent_scalar("tag:yaml.org,2002:str", k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.MappingNode("tag:yaml.org,2002:map", items, flow_style=False)


_QuotedStrings.add_representer(
    str, lambda dumper, value: dumper.represent_scalar("tag:yaml.org,2002:str", value, style="'"))
_QuotedStrings.add_representer(dict, _mapping)


def overrides_file(process: Process, directory) -> pathlib.Path:
    """A node's parameter overrides as a ROS parameter file (``/**``), every string quoted, in
    ``directory`` (the run's own folder: they document the run and are no temporary files left
    behind); returns its path, ``<directory>/<x__compensator>.yaml``. For launch: launch_ros
    writes a parameter dict with ``yaml.dump``, which leaves ``y`` unquoted even as
    ``ParameterValue(..., value_type=str)``, and the node then dies with
    InvalidParameterTypeException (BOOL, expecting STRING).
    """
    path = pathlib.Path(directory) / (process.name.replace("/", "__") + ".yaml")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.dump({"/**": {"ros__parameters": process.parameters}}, Dumper=_QuotedStrings,
                              default_flow_style=False))
    return path
