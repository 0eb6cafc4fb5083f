# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop's process list and the parameter files it gives launch (ROS-free)."""
import re

import pytest
import yaml

from piezo_analysis.loop_processes import LoopConfig, loop_processes, overrides_file


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_overrides_files_quote_every_string(tmp_path, axis):
    """rcl reads a bare y as a boolean (launch_ros' own dict files failed with axis:=y)."""
    for process in loop_processes(LoopConfig(bag=str(tmp_path / "bag"), axis=axis)):
        path = overrides_file(process.parameters, directory=str(tmp_path))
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
