# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`paper_via_ros`: a configuration of the paper experiment through the ROS nodes agrees with offline."""
import json

from piezo_bringup.via_ros import main


def test_via_ros_agrees_with_offline_within_5_percent(tmp_path):
    assert main(["Nk1000_Nt7", "--set", "B", "--duration", "12", "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "via_ros.json").read_text())
    print(result)
    assert all(n == 0 for n in result["missing_samples"].values())
    assert result["relative_difference"] < 0.05
