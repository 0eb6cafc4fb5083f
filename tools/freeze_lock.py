#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Print a pinned lock file for the running venv (used by ``make lock``).

Only distributions that pip installed are listed: the rosidl dist-infos embedded in the
ros-* wheels (rclpy, std_msgs, ...) come with their wheels and have no wheel of their own.
"""
import json
import subprocess
import sys

HEADER = """\
# Pinned wheels for the whole workspace (ROS 2 Jazzy from PyPI + the project's Python deps).
# Resolved from requirements.in in a clean Python 3.11 venv; regenerate with `make lock`.
# The rosidl dist-infos embedded in the ros-* wheels (rclpy, std_msgs, ...) are not listed:
# their ros-* wheels install them. The venv's own setuptools (65.5) is kept on purpose."""

report = json.loads(subprocess.check_output([sys.executable, "-m", "pip", "inspect"], stderr=subprocess.DEVNULL))
pins = sorted((f"{d['metadata']['name']}=={d['metadata']['version']}" for d in report["installed"]
               if d.get("installer") == "pip" and d["metadata"]["name"].lower() not in {"pip", "setuptools"}),
              key=str.lower)
print(HEADER)
print("\n".join(pins))
