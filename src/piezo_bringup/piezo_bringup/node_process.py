# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Start a node executable as launch does, in its own process group, and signal that group.

``ros2 run`` (ros2cli's ros2run) starts the node as a *child* and does not forward a signal
sent to its own PID: a SIGINT or SIGKILL aimed at the wrapper leaves the node running. The
loop tools and the tests therefore start ``<prefix of PKG>/lib/PKG/EXE`` directly (resolved
through the ament index, as launch_ros does) with ``start_new_session=True``, and signal the
whole process group, so a node and anything it started stop together.
"""
from __future__ import annotations

import os
import pathlib
import signal
import subprocess


class ExecutableNotFound(LookupError):
    pass


def executable_path(package: str, executable: str) -> pathlib.Path:
    """``<prefix of package>/lib/<package>/<executable>`` through the ament index."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        path = pathlib.Path(get_package_prefix(package)) / "lib" / package / executable
    except PackageNotFoundError as exc:
        raise ExecutableNotFound(f"package {package!r} not found (is the workspace sourced?)") from exc
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise ExecutableNotFound(f"no executable {executable!r} in package {package!r} ({path})")
    return path


def start(package: str, executable: str, args: list[str] = (), **popen_kwargs) -> subprocess.Popen:
    """Start the executable with ``args`` as the leader of a new process group."""
    return subprocess.Popen([str(executable_path(package, executable)), *args], start_new_session=True,
                            **popen_kwargs)


def signal_group(process: subprocess.Popen, signum: int) -> None:
    """Send ``signum`` to the process group ``process`` leads (nothing if it is gone)."""
    try:
        os.killpg(process.pid, signum)
    except ProcessLookupError:
        pass


def stop(process: subprocess.Popen, timeout: float = 10.0) -> int:
    """SIGINT to the group, then SIGKILL after ``timeout`` s; returns the exit code."""
    if process.poll() is None:
        signal_group(process, signal.SIGINT)
        try:
            return process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pass
    signal_group(process, signal.SIGKILL)      # and whatever it left behind in its group
    return process.wait()
