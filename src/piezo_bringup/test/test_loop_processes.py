# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop's process list and the parameter files it gives launch (ROS-free)."""
import re

import pytest
import yaml

from piezo_bringup.loop_processes import LoopConfig, check_trajectories, loop_processes, overrides_file


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_overrides_files_quote_every_string(tmp_path, axis):
    """rcl reads a bare y as a boolean (launch_ros' own dict files failed with axis:=y)."""
    for process in loop_processes(LoopConfig(bag=str(tmp_path / "bag"), axes=(axis,))):
        path = overrides_file(process, tmp_path)
        text = open(path).read()
        assert yaml.safe_load(text) == {"/**": {"ros__parameters": process.parameters}}
        unquoted = [line for line in text.splitlines()
                    if re.fullmatch(r"\s*(- |\S+: )[A-Za-z_/].*", line) and not line.rstrip().endswith(":")]
        assert not unquoted, (process.name, unquoted)
        if "axis" in process.parameters or "axes" in process.parameters:
            assert f"'{axis}'" in text


def test_a_run_needs_a_bag_path():
    with pytest.raises(ValueError, match="no bag path"):
        loop_processes(LoopConfig(bag=""))


def test_three_axes_are_three_namespaced_sets_around_one_stage_and_one_recorder(tmp_path):
    processes = loop_processes(LoopConfig(bag=str(tmp_path / "bag"), axes="x,y,z", trajectory_set="xyz"))
    names = [p.name for p in processes]
    assert names[0] == "stage" and names.count("recorder") == 1 and names[-3:] == ["x/planner", "y/planner",
                                                                                   "z/planner"]
    for axis in "xyz":
        mine = [p for p in processes if p.namespace == f"/{axis}"]
        assert sorted(p.node_name for p in mine) == ["compensator", "identifier", "planner"]
        assert all(p.parameters["axis"] == axis for p in mine)
        assert next(p for p in mine if p.node_name == "compensator").parameters["handover_file"].endswith(
            f".{axis}.handover")
    stage = processes[0]
    recorder = next(p for p in processes if p.name == "recorder")
    assert stage.parameters["axes"] == ["x", "y", "z"]
    assert recorder.parameters["stop_on_final"] == ["/x/measured", "/y/measured", "/z/measured"]
    assert len(recorder.parameters["topics"]) == 3 * 5 + 1


def test_bad_axes_and_sets_are_refused(tmp_path):
    for axes in ("", "x,x", "w"):
        with pytest.raises(ValueError, match="axes"):
            LoopConfig(bag=str(tmp_path / "bag"), axes=axes)
    with pytest.raises(ValueError, match="xyz"):
        LoopConfig(bag=str(tmp_path / "bag"), trajectory_set="xyz", stage="unipolar")


def test_a_sample_time_reaches_every_node_and_the_stage_axes(tmp_path):
    fast = {p.name: p.parameters for p in loop_processes(
        LoopConfig(bag=str(tmp_path / "bag"), axes=("x", "z"), sample_time=1e-4, chunk_size=100))}
    for name in ("x/planner", "x/compensator", "x/identifier", "z/planner", "z/compensator", "z/identifier"):
        assert fast[name]["sample_time"] == 1e-4, name
    assert fast["stage"]["x.sample_time_s"] == fast["stage"]["z.sample_time_s"] == 1e-4
    # At the nodes' own 1 ms nothing is given: the user's parameter files keep their value.
    default = loop_processes(LoopConfig(bag=str(tmp_path / "bag")))
    assert not any("sample_time" in k for p in default for k in p.parameters)
    with pytest.raises(ValueError, match="sample time"):
        LoopConfig(bag=str(tmp_path / "bag"), sample_time=0.0)


def test_an_open_loop_drive_runs_stage_recorder_and_planners_on_the_command_topic(tmp_path):
    drive = tmp_path / "drive.csv"
    drive.write_text("t,x\n0,0\n0.001,0.5\n0.002,1.0\n")
    processes = loop_processes(LoopConfig(bag=str(tmp_path / "bag"), axes=("x", "y"), drive_file=str(drive)))
    assert [p.name for p in processes] == ["stage", "recorder", "x/planner", "y/planner"]
    planner = processes[2].parameters
    assert planner["output_topic"] == "command" and planner["trajectory_column"] == "x"
    assert planner["y_limits"] == [-7.5, 7.5] and planner["max_rate"] == 1000.0    # the amplifier's, not y's
    check_trajectories(processes)


def test_an_impossible_trajectory_is_refused_before_any_process_starts(tmp_path):
    from piezo_hysteresis import ModelError
    fast = tmp_path / "fast.csv"
    fast.write_text("t,x\n0,0\n0.001,5.0\n0.002,5.0\n")                           # 5000 V/s
    with pytest.raises(ModelError, match="faster than the compensator's slew limit"):
        check_trajectories(loop_processes(LoopConfig(bag=str(tmp_path / "b1"), drive_file=str(fast))))
    far = tmp_path / "far.csv"
    far.write_text("t,y\n0,0\n0.001,0.01\n0.002,12.0\n")
    with pytest.raises(ModelError, match="outside the stage's range"):
        check_trajectories(loop_processes(LoopConfig(bag=str(tmp_path / "b2"), trajectory_file=str(far))))
    check_trajectories(loop_processes(LoopConfig(bag=str(tmp_path / "b3"), axes=("x", "y"), trajectory_set="raster",
                                                 line_rate=100.0)))
    with pytest.raises(ValueError, match="one or two axes"):
        LoopConfig(bag=str(tmp_path / "b4"), axes=("x", "y", "z"), trajectory_set="spiral")
