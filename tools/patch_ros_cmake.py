#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Point the ROS wheels' exported CMake files at this venv's Python and numpy headers.

The ros-jazzy-*msgs* wheels were built in a manylinux container; about 20 exported
``share/*/cmake/export_*__rosidl_generator_pyExport.cmake`` files name the container's
``/opt/python/cp311-cp311/...`` include directories, and CMake's generate step then fails
for any custom message package ("includes non-existent path"). Run after every
(re)install of those wheels; it is idempotent.
"""
import pathlib
import sys
import sysconfig

import numpy

CONTAINER_PY_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
CONTAINER_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    replacements = {
        CONTAINER_NUMPY_INCLUDE: numpy.get_include(),
        CONTAINER_PY_INCLUDE: sysconfig.get_paths()["include"],
    }
    patched = 0
    for path in sorted(prefix.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        new = text
        for old, repl in replacements.items():  # numpy first: it contains the python prefix
            new = new.replace(old, repl)
        if new != text:
            path.write_text(new)
            patched += 1
    print(f"patch_ros_cmake: {patched} CMake file(s) re-pointed to {prefix}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
