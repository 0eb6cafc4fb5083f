# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The processes of one tracking run, described once for `run_loop` and for `launch/loop.launch.py`."""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import yaml

from piezo_experiments.params_files import MODEL_FILE, variant_files
from piezo_hysteresis.runtime.preview import read_dynamics


#: The planner's trajectory sets (trajectory_planner config/set_*.yaml, scan_*.yaml).
SCANS = ("raster", "lissajous", "spiral")
TRAJECTORY_SETS = ("a", "b", "xyz", *SCANS)


@dataclass(frozen=True)
class LoopConfig:
    """A tracking run: which axes, which trajectory set, the identifier's N_k and N_t, pacing."""

    bag: str
    axes: tuple = ("x",)             # one planner, compensator and identifier per axis (namespace /<axis>)
    trajectory_set: str = "b"        # "a" = {-3, 0, 3}, "b" = {-3, -1, 0, 1, 3} on each axis; "xyz": 3-D points;
                                     # "raster", "lissajous", "spiral": a scan of the (first two) axes
    trajectory_file: str = ""        # a user's y_d (CSV t,y), played by every axis' planner instead of the set
    drive_file: str = ""             # a drive x (CSV t,x) sent open loop to the stage: no compensator, no identifier
    stage_params: str = ""           # a further parameter file for the simulated stage (diagnose's sim_params.yaml)
    dynamics_file: str = ""          # dynamics.yaml: the compensators invert them, the planners send the preview
    learning: bool = False           # a scan's fast axis learns a correction across its periods (two lines)
    line_rate: float = 0.0           # a raster's lines per second (0: scan_raster.yaml's)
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
        if self.trajectory_set not in TRAJECTORY_SETS:
            raise ValueError(f"trajectory set {self.trajectory_set!r}: choose one of {', '.join(TRAJECTORY_SETS)}")
        if self.trajectory_set in SCANS and (len(axes) > 2 or self.stage == "unipolar"):
            raise ValueError(f"the {self.trajectory_set} scan moves one or two axes in sensor volts of the bipolar "
                             "stage; give --axes x,y (or one axis) and the bipolar stage")
        if self.drive_file and self.trajectory_file:
            raise ValueError("a drive (open loop) and a trajectory (tracked) at once: give one of them")
        if self.learning and self.trajectory_set != "raster":
            raise ValueError("learning across lines needs a periodic scan: --set raster")
        if self.line_rate and not 0.1 <= self.line_rate <= 200.0:
            raise ValueError(f"line rate {self.line_rate!r} Hz: between 0.1 and 200")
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


def _raster_period(cfg: LoopConfig) -> int:
    """Samples per period of a raster's fast axis (two lines), its line rate from the run or the file."""
    from piezo_experiments.params_files import read_parameters
    rate = cfg.line_rate or float(read_parameters("/x/planner", [("trajectory_planner", "scan_raster.yaml")])
                                  .get("line_rate", 10.0))
    return int(round(2.0 / rate / cfg.sample_time))


def _drive_planner(cfg: LoopConfig, axis: str, ts: dict) -> Process:
    """A planner that plays the drive file's x on the axis' command topic (an open-loop experiment,
    e.g. the diagnosis' next_experiment.csv), checked against the amplifier's range and slew.
    """
    planner = {"axis": axis, "duration": cfg.duration, "rate_factor": cfg.rate_factor, "chunk_size": cfg.chunk_size,
               "pattern": "file", "trajectory_file": cfg.drive_file, "trajectory_column": "x",
               "output_topic": "command", "resume": False, "max_lead": 0.0,
               "start_when": [f"/{axis}/command:2", "ready:/stage", "ready:/recorder"], "start_delay": 0.0,
               **DRIVE_LIMITS[cfg.stage], **ts}
    return Process(f"{axis}/planner", "trajectory_planner", "planner", (("trajectory_planner", "planner.yaml"),),
                   planner, f"/{axis}")


#: The amplifier's input range and slew (the compensator's x_min, x_max, slew_rate) that an
#: open-loop drive is checked against, per stage variant.
DRIVE_LIMITS = {"bipolar": {"y_limits": [-7.5, 7.5], "max_rate": 1000.0},
                "unipolar": {"y_limits": [-1.0, 7.5], "max_rate": 1000.0}}


def loop_processes(cfg: LoopConfig) -> list[Process]:
    """Stage, identifier, compensator, recorder and planner, in start order."""
    if not cfg.bag:
        # The handover record goes beside the bag: without one it would land in the working directory.
        raise ValueError("no bag path: the recorder needs one, and the handover record goes beside it")
    variant = variant_files(cfg.stage)
    if cfg.trajectory_set in SCANS:
        trajectory_file = f"scan_{cfg.trajectory_set}.yaml"
    else:
        trajectory_file = f"set_{cfg.trajectory_set}{'_unipolar' if cfg.stage == 'unipolar' else ''}.yaml"
    pattern = {}
    if cfg.trajectory_file:
        pattern = {"pattern": "file", "trajectory_file": cfg.trajectory_file}
    elif cfg.trajectory_set in SCANS:
        others = [a for a in ("x", "y", "z") if a not in cfg.axes]
        pattern = {"scan_axes": list(cfg.axes) if len(cfg.axes) == 2 else [cfg.axes[0], others[0]],
                   **({"line_rate": cfg.line_rate} if cfg.line_rate else {})}
    types = {"desired": "SampleChunk", "command": "SampleChunk", "measured": "SampleChunk", "database": "Database",
             "weights": "Weights"}
    if cfg.drive_file:
        types = {"command": "SampleChunk", "measured": "SampleChunk"}
    recorder_topics = [f"/{a}/{t}:piezo_msgs/msg/{m}" for a in cfg.axes for t, m in types.items()]
    recorder_topics.append("/diagnostics:diagnostic_msgs/msg/DiagnosticArray")
    # The readiness handshake (node_support.ReadyAnnouncer): each node announces on /loop_ready
    # once the peers of its own endpoints are matched (by DDS, seen from its side), and each
    # planner holds sample 0 until it has heard the nodes of its axis, the stage and the
    # recorder, and its own publisher is matched. This replaces a fixed start delay: in one
    # CI run the identifier got database 0 2.3 s late because discovery was still going on.
    stage_ready = [w for a in cfg.axes for w in (f"/{a}/command:1", f"/{a}/measured:{1 if cfg.drive_file else 2}")]
    recorder_ready = [f"/{a}/{t}:1" for a in cfg.axes for t in types]
    coupled = (("piezo_sim", "stage_coupled.yaml"),) if cfg.coupling else ()
    # The sample time is given only when it is not the 1 ms of the nodes' files (model.yaml, planner.yaml,
    # the stage's default), so a user's files keep theirs otherwise.
    ts = {"sample_time": cfg.sample_time} if cfg.sample_time != 1e-3 else {}
    stage_ts = {f"{a}.sample_time_s": cfg.sample_time for a in cfg.axes} if ts else {}
    # (an absolute path joins to itself under any package's share/config)
    extra = (("piezo_sim", str(pathlib.Path(cfg.stage_params).resolve())),) if cfg.stage_params else ()
    stage = Process("stage", "piezo_sim", "stage", (("piezo_sim", "stage.yaml"), *variant, *coupled, *extra),
                    {"axes": list(cfg.axes), "seed": cfg.seed, "ready_when": stage_ready,
                     "state_file": stage_state_path(cfg), **stage_ts})
    # After the final measured chunks the last databases and their weights are still on their
    # way (the identifiers' solves): 2 s of quiet on the loop's topics ends the recording.
    recorder = Process("recorder", "piezo_recorder", "recorder", (("piezo_recorder", "recorder.yaml"),),
                       {"output": cfg.bag, "topics": recorder_topics,
                        "stop_on_final": [f"/{a}/measured" for a in cfg.axes], "drain_time": 2.0,
                        "ready_when": recorder_ready})
    if cfg.drive_file:
        return [stage, recorder, *(_drive_planner(cfg, a, ts) for a in cfg.axes)]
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
        if cfg.learning and a == cfg.axes[0]:
            compensator["learning_period"] = _raster_period(cfg)
        if cfg.dynamics_file:
            compensator["dynamics_file"] = cfg.dynamics_file
            pattern = {**pattern, "preview_samples": read_dynamics(cfg.dynamics_file, cfg.sample_time).preview}
        identifier = {"axis": a, "window_size": cfg.window_size, **cfg.identifier_options, **ts,
                      "ready_when": [f"/{a}/database:1", f"/{a}/weights:2"]}
        start_when = [f"/{a}/desired:2", f"ready:/{a}/identifier", f"ready:/{a}/compensator", "ready:/stage",
                      "ready:/recorder"]
        planner = {"axis": a, "duration": cfg.duration, "rate_factor": cfg.rate_factor, "chunk_size": cfg.chunk_size,
                   "seed": cfg.seed, "start_when": start_when, "start_delay": 0.0, **pattern, **ts}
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


def check_trajectories(processes) -> None:
    """Every planner's trajectory built from the parameters it will get (its files, then the run's)
    and checked as the node checks it (trajectory_planner.patterns): an impossible one is refused
    here, with the reason, before any process starts. Raises ModelError.
    """
    from piezo_experiments.params_files import read_parameters
    from trajectory_planner.parameters import SPECS
    from trajectory_planner.patterns import trajectory_from
    for process in processes:
        if process.executable != "planner":
            continue
        values = {spec.name: spec.default for spec in SPECS}
        values.update(read_parameters("/" + process.name, process.params_files))
        values.update(process.parameters)
        trajectory_from(values)
