# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_bringup run_loop`: the whole tracking loop as separate processes, recorded to a bag.

Starts the stage, and per axis (``--axes x,y,z``) an identifier, compensator and planner in
the axis' namespace (``/x/compensator``), and one recorder (each by its executable, as
launch does, in its own process group, with its shipped YAML; ``--composed``: all of them
in one process on one executor, ``loop_process``), waits until every planner's last sample
has come back from the stage and the recorder has closed the bag, then stops the other
nodes (SIGTERM to their process groups, SIGKILL after STOP_WAIT_S), and prints a summary (samples per
topic and lost, the tracking NRMSE from database 3 against uncompensated, where the bag
is; ``--quiet``: only errors). Exit code 0, also after a Ctrl-C or SIGTERM at any moment
(every node stopped, the bag closed, the summary of what was recorded); 3 if samples were
lost; 1 if a node failed. Logs:
``<out>/logs/<node>.log`` (``logs/x/compensator.log``). The same processes and parameters
as `launch/loop.launch.py` for users with a full ROS 2 install.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import re
import signal
import subprocess
import sys
import time
import dataclasses
from dataclasses import dataclass

from piezo_hysteresis import ModelError
from piezo_ros.stopping import StopRequest

from . import node_process
from .composed import write_description
from .loop_processes import (TRAJECTORY_SETS, LoopConfig, Process, check_trajectories, handover_path, loop_processes,
                             ros_value, stage_state_path)

#: After the stop request (SIGTERM to every node's group) the loop waits this long for its
#: nodes, then sends SIGKILL to what is left [s] (within the 5 s ros2 launch allows).
STOP_WAIT_S = 5.0


def _share(package: str) -> pathlib.Path:
    from ament_index_python.packages import get_package_share_directory
    return pathlib.Path(get_package_share_directory(package))


def node_arguments(process) -> list[str]:
    """The node's ``--ros-args``: its namespace, its shipped YAML files, then the run's parameters."""
    cmd = ["--ros-args"] + (["-r", f"__ns:={process.namespace}"] if process.namespace != "/" else [])
    for package, name in process.params_files:
        cmd += ["--params-file", str(_share(package) / "config" / name)]
    for key, value in process.parameters.items():
        cmd += ["-p", f"{key}:={ros_value(value)}"]
    return cmd


@dataclass
class Restart:
    """A fault to inject: kill process ``name`` (its process group) with ``sig`` once the log of
    ``watch`` (default: ``name``) matches the regular expression ``kill_after``, start it again
    ``down_s`` wall seconds later. For tests of a node restarted mid-run.
    """

    name: str
    kill_after: str
    down_s: float
    sig: int = signal.SIGKILL
    state: str = "waiting"       # waiting -> down -> restarted
    killed_at: float = 0.0
    watch: str = ""


def shut_down(procs: dict) -> dict:
    """Every process stopped, in parallel: SIGTERM to each group, SIGKILL to the groups after
    STOP_WAIT_S (and to whatever a leader that has exited left behind in its group); returns
    name -> exit code. SIGTERM, not SIGINT: a node handles both as a request to stop, and one
    still starting (before its script's first lines) ends quietly instead of with a
    KeyboardInterrupt traceback.
    """
    for p in procs.values():
        if p.poll() is None:
            node_process.signal_group(p, signal.SIGTERM)
    deadline = time.monotonic() + STOP_WAIT_S
    while time.monotonic() < deadline and any(p.poll() is None for p in procs.values()):
        time.sleep(0.05)
    for p in procs.values():
        node_process.signal_group(p, signal.SIGKILL)
    return {name: p.wait() for name, p in procs.items()}


def run(cfg: LoopConfig, log_dir: pathlib.Path, timeout: float | None = None, quiet: bool = False,
        restart: Restart | None = None, stop: StopRequest | None = None) -> int:
    """Run the loop; returns 0 when the recorder closed the bag after the final sample, 130 (143)
    when a SIGINT (SIGTERM) stopped it first (``stop`` asked: the nodes stopped, the bag closed).
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    # Records left by a compensator or stage killed in an earlier run into the same place are
    # not this run's: the new nodes must start relaxed, not resume them.
    for axis in cfg.axes:
        pathlib.Path(handover_path(cfg, axis)).unlink(missing_ok=True)
        pathlib.Path(stage_state_path(cfg).format(axis=axis)).unlink(missing_ok=True)
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    procs = {}
    logs = {}
    budget = timeout if timeout is not None else cfg.duration / cfg.rate_factor * 1.5 + 60.0
    processes = {process.name: process for process in loop_processes(cfg)}
    arguments = {name: node_arguments(process) for name, process in processes.items()}
    if cfg.composed:
        if restart is not None:
            raise ValueError("a restart of one node needs the nodes in processes of their own (composed=False)")
        # One process (composed.py) runs them all: it stands for the recorder, ending when the bag is closed.
        description = write_description(processes.values(), log_dir.parent / "params" / "loop.yaml")
        processes = {"recorder": Process("loop", "piezo_bringup", "loop_process", (), {})}
        arguments = {"recorder": [str(description)]}
    stopped = (lambda: bool(stop)) if stop is not None else (lambda: False)

    def start(name):
        process = processes[name]
        return node_process.start(process.package, process.executable, arguments[name],
                                  stdout=logs[name], stderr=subprocess.STDOUT, env=env)

    try:
        for name, process in processes.items():
            if stopped():
                break
            (log_dir / process.name).parent.mkdir(parents=True, exist_ok=True)
            logs[name] = open(log_dir / f"{process.name}.log", "w")
            procs[name] = start(name)
        if not quiet and not stopped():
            print(f"started {', '.join(processes[n].name for n in procs)}"
                  + (f" ({', '.join(p.name for p in loop_processes(cfg))} in one process)" if cfg.composed else "")
                  + f"; logs in {log_dir}", flush=True)
        started = time.monotonic()
        deadline = started + budget
        while time.monotonic() < deadline and not stopped():
            if procs["recorder"].poll() is not None:
                break
            if restart is not None:
                elapsed = time.monotonic() - started
                watched = (log_dir / f"{restart.watch or restart.name}.log").read_text()
                if restart.state == "waiting" and re.search(restart.kill_after, watched):
                    node_process.signal_group(procs[restart.name], restart.sig)
                    procs[restart.name].wait()
                    restart.state, restart.killed_at = "down", elapsed
                elif restart.state == "down" and elapsed >= restart.killed_at + restart.down_s:
                    logs[restart.name].write(f"\n--- restarted by run_loop at {elapsed:.1f} s ---\n")
                    logs[restart.name].flush()
                    procs[restart.name] = start(restart.name)
                    restart.state = "restarted"
            # Only the planner may finish on its own (after its last sample), and a process
            # the injected fault has taken down.
            down = restart.name if restart is not None and restart.state == "down" else None
            crashed = [n for n, p in procs.items() if p.poll() is not None and n != down
                       and not (n.endswith("planner") and p.poll() == 0)]
            if crashed:
                print(f"run_loop: {', '.join(crashed)} exited early (see {log_dir})", file=sys.stderr)
                return 1
            time.sleep(0.2)
        else:
            if not stopped():
                print(f"run_loop: no final sample after {budget:.0f} s; stopping (see {log_dir})", file=sys.stderr)
                return 1
        if stopped():
            return 128 + stop.signal
        return procs["recorder"].returncode
    finally:
        if stop is not None:
            stop.ignore_further()     # (the nodes' shut-down must not be interrupted)
        shut_down(procs)
        for fh in logs.values():
            fh.close()


def parser(description: str = __doc__.splitlines()[0], out_help: str | None = None) -> argparse.ArgumentParser:
    """The loop's command-line options (defaults: LoopConfig's); ``--out`` is required unless
    ``out_help`` describes a default.
    """
    default = {f.name: f.default for f in dataclasses.fields(LoopConfig)}
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", required=out_help is None, type=pathlib.Path,
                    help=out_help or "output directory (bag, logs)")
    ap.add_argument("--axes", default="x", help="axes to run, comma-separated: x, y, z (default x); one planner, "
                    "compensator and identifier per axis, namespaced /<axis>")
    ap.add_argument("--set", dest="trajectory_set", default=None, type=str.lower, choices=TRAJECTORY_SETS,
                    help="trajectory set A {-3,0,3} or B {-3,-1,0,1,3} per axis, xyz: 3-D pick-and-place between "
                    "five points, or a raster, lissajous or spiral scan of the (two) axes (trajectory_planner "
                    "config/scan_*.yaml) (default: B for one axis, xyz for several)")
    ap.add_argument("--trajectory", type=pathlib.Path, metavar="FILE", help="track a y_d of your own: a CSV with "
                    "header t,y at the loop's sample time, played by every axis (instead of --set)")
    ap.add_argument("--drive", type=pathlib.Path, metavar="FILE", help="send a drive open loop: a CSV with header "
                    "t,x [V] at the loop's sample time (e.g. the diagnosis' next_experiment.csv), or a bag of a "
                    "run whose commands are replayed, goes to every axis' stage input as it is, checked against "
                    "the amplifier's range and slew; recorded for diagnose (no compensator, no identifier)")
    ap.add_argument("--stage-params", type=pathlib.Path, metavar="FILE", help="a further parameter file for the "
                    "simulated stage, e.g. the sim_params.yaml diagnose writes (its effects switched on)")
    ap.add_argument("--dynamics", type=pathlib.Path, metavar="FILE", help="dynamics.yaml (diagnose writes it): "
                    "the compensators invert its delay, amplifier low-pass and resonance with the preview the "
                    "planners send")
    ap.add_argument("--learning", action="store_true", help="--set raster: the fast axis learns a correction "
                    "across its lines (iterative learning control; with --dynamics)")
    ap.add_argument("--line-rate", type=float, default=0.0, help="--set raster: lines per second (0.1-200; default "
                    "scan_raster.yaml's 10)")
    ap.add_argument("--duration", type=float, default=default["duration"],
                    help="simulated seconds (default %(default)g)")
    ap.add_argument("--database-size", type=int, default=default["database_size"], help="N_k (default %(default)d)")
    ap.add_argument("--window", type=int, default=default["window_size"], help="N_t (default %(default)d)")
    ap.add_argument("--rate-factor", type=float, default=default["rate_factor"],
                    help="simulated s per wall s (default %(default)g)")
    ap.add_argument("--chunk-size", type=int, default=None, help="samples per message (default 10 for one axis, 50 "
                    "for several: eleven processes on two cores fall behind with 10; docs/ros.md)")
    ap.add_argument("--sample-time", type=float, default=default["sample_time"],
                    help="T_s [s] of every node and the stage (default "
                    "0.001; 0.0001 for 10 kHz, with --chunk-size 100 or more)")
    ap.add_argument("--seed", type=int, default=default["seed"])
    ap.add_argument("--stage", default=default["stage"], choices=("bipolar", "unipolar"),
                    help="simulated stage: bipolar (+-7.5 V, sensor volts) or unipolar (-1 ... 7.5 V, sensor um "
                    "with an offset; config/unipolar.yaml)")
    ap.add_argument("--coupling", action="store_true", help="the stage's axes coupled (piezo_sim "
                    "config/stage_coupled.yaml: 1 %% of x on z, 0.5 %% of z on y)")
    ap.add_argument("--initial-weights", type=pathlib.Path, help="weights file the compensator starts from")
    ap.add_argument("--composed", action="store_true", help="every node in one process on one executor "
                    "(piezo_bringup loop_process), as ROS users compose nodes; the same samples")
    return ap


def drive_from_bag(bag: pathlib.Path, csv: pathlib.Path, axis: str) -> pathlib.Path:
    """The commands of a recorded run as a drive file (t,x): ``--drive BAG`` replays them open
    loop, e.g. on the stage without the physics a diagnosis looks for (its simulation).
    """
    import numpy as np

    from piezo_recordings.bag import read_loop_bag
    try:
        track = read_loop_bag(bag, axis).tracks[f"/{axis}/command"]
    except (KeyError, FileNotFoundError, OSError) as exc:
        raise ValueError(f"--drive {bag}: no /{axis}/command in it ({exc})") from exc
    if track.missing.size:
        raise ValueError(f"--drive {bag}: {track.missing.size} commands missing: not a drive to replay")
    csv.parent.mkdir(parents=True, exist_ok=True)
    t = np.arange(track.values.shape[0]) * track.sample_time
    np.savetxt(csv, np.column_stack([t, track.values]), delimiter=",", header="t,x", comments="", fmt="%.17g")
    return csv


def config_from(args) -> LoopConfig:
    several = "," in args.axes
    trajectory_set = args.trajectory_set or ("xyz" if several else "b")
    files = {}
    for name in ("trajectory", "drive", "stage_params", "dynamics"):
        path = getattr(args, name)
        if name == "drive" and path is not None and path.is_dir():
            path = drive_from_bag(path, args.out / "drive.csv", args.axes.split(",")[0])
        if path is not None and not path.is_file():
            raise ValueError(f"--{name.replace('_', '-')} {path}: no such file")
        files[name] = str(path.resolve()) if path is not None else ""
    return LoopConfig(bag=str(args.out / "bag"), axes=args.axes, trajectory_set=trajectory_set,
                      trajectory_file=files["trajectory"], drive_file=files["drive"],
                      stage_params=files["stage_params"], dynamics_file=files["dynamics"],
                      learning=args.learning, line_rate=args.line_rate,
                      duration=args.duration, database_size=args.database_size, window_size=args.window,
                      rate_factor=args.rate_factor, chunk_size=args.chunk_size or (50 if several else 10),
                      sample_time=args.sample_time, seed=args.seed, stage=args.stage,
                      initial_weights=str(args.initial_weights.resolve()) if args.initial_weights else "",
                      coupling=args.coupling, composed=args.composed)


def main(argv=None) -> int:
    stop = StopRequest()              # from here a Ctrl-C stops the loop cleanly (nodes, then the bag)
    ap = parser()
    ap.add_argument("--quiet", action="store_true", help="no summary, only errors (for scripts)")
    args = ap.parse_args(argv)
    if (args.out / "bag").exists():
        print(f"run_loop: {args.out / 'bag'} exists already; choose another --out", file=sys.stderr)
        return 2
    try:
        cfg = config_from(args)
    except ValueError as exc:
        print(f"run_loop: {exc}", file=sys.stderr)
        return 2
    try:
        check_trajectories(loop_processes(cfg))
    except ModelError as exc:
        print(f"run_loop: refused before anything moved: {exc}", file=sys.stderr)
        return 2
    rc = run(cfg, args.out / "logs", quiet=args.quiet, stop=stop)
    bag = pathlib.Path(cfg.bag)
    if stop:
        # Asked to stop, and stopped cleanly: exit 0, as ROS nodes and ros2 launch do (ros2run
        # would call 130 a failure); the summary below says how far the run came.
        rc = 0
        if not args.quiet:
            print(f"run_loop: stopped by {signal.Signals(stop.signal).name}; every node stopped")
    if not (bag / "metadata.yaml").is_file():
        if not stop:
            print(f"run_loop: no closed bag at {bag} (see {args.out / 'logs'})", file=sys.stderr)
        return rc or (0 if stop else 1)
    if cfg.drive_file:
        from .tracking_report import summarise_drive
        try:
            lines, lost = summarise_drive(bag, cfg.axes)
        except KeyError:
            lines, lost = ["run_loop: the bag holds no samples (stopped before the first one)"], 0
        if not args.quiet:
            print("\n".join([*lines, f"bag: {bag}"]))
        if rc == 0 and lost:
            print(f"run_loop: {lost} samples lost (see the bag and {args.out / 'logs'})", file=sys.stderr)
            return 3
        return rc
    from .tracking_report import summarise_run
    try:
        summaries = summarise_run(bag, cfg.axes, cfg.database_size, cfg.seed, cfg.stage, cfg.stage_params)
    except KeyError:                              # a bag closed before the first sample came
        summaries = []
        if not args.quiet:
            print("run_loop: the bag holds no samples (stopped before the first one)")
    if not args.quiet:
        for s in summaries:
            print(s.line())
        print(f"bag: {bag}")
    lost = sum(s.lost_total for s in summaries)
    if rc == 0 and lost:
        print(f"run_loop: {lost} samples lost (see the bag and {args.out / 'logs'})", file=sys.stderr)
        return 3
    return rc


if __name__ == "__main__":
    sys.exit(main())
