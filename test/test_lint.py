# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Lint of the whole workspace: ruff (pycodestyle, pyflakes, pep257 docstrings; ruff.toml),
copyright headers, and every package.xml: well formed, format 3, complete, and declaring
every package its Python code imports.
"""
import ast
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEADER = ("# Copyright 2026 The piezo_mpi authors", "# SPDX-License-Identifier: Apache-2.0")
LICENSE = "Apache-2.0"
#: Python module -> the rosdep key a package.xml names for it.
ROSDEP = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "numba": "python3-numba", "yaml": "python3-yaml",
    "proxsuite": "python3-proxsuite-pip", "qpsolvers": "python3-qpsolvers-pip", "matplotlib": "python3-matplotlib",
    "statsmodels": "python3-statsmodels", "tqdm": "python3-tqdm", "rosbags": "python3-rosbags-pip",
    "psutil": "python3-psutil", "pytest": "python3-pytest", "hypothesis": "python3-hypothesis",
    "dask": "python3-dask", "distributed": "python3-distributed",
    "rclpy": "rclpy", "rcl_interfaces": "rcl_interfaces", "diagnostic_msgs": "diagnostic_msgs",
    "std_msgs": "std_msgs", "builtin_interfaces": "builtin_interfaces", "lifecycle_msgs": "lifecycle_msgs",
    "launch": "launch",
    "launch_ros": "launch_ros", "ament_index_python": "ament_index_python", "piezo_msgs": "piezo_msgs",
    "piezo_hysteresis": "piezo_hysteresis", "piezo_sim": "piezo_sim", "piezo_recordings": "piezo_recordings",
    "piezo_diagnosis": "piezo_diagnosis", "piezo_experiments": "piezo_experiments", "piezo_bringup": "piezo_bringup",
    "piezo_recorder": "piezo_recorder",
    "piezo_compensator": "piezo_compensator", "piezo_identifier": "piezo_identifier",
    "trajectory_planner": "trajectory_planner", "piezo_ros": "piezo_ros",
}
#: What the ROS-free core must not import (its nodes' glue lives in piezo_ros).
ROS_MODULES = {"rclpy", "rcl_interfaces", "diagnostic_msgs", "std_msgs", "builtin_interfaces", "piezo_msgs",
               "piezo_ros", "launch", "launch_ros", "ament_index_python"}
#: Imported only by setup.py, or test helpers that live beside the tests.
NOT_DEPENDENCIES = {"setuptools", "conftest", "loop_fixture"}


def tracked(pattern: str) -> list[pathlib.Path]:
    out = subprocess.run(["git", "ls-files", pattern], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip("not a git checkout: the tracked files are unknown")
    return [ROOT / f for f in out.stdout.split()]


def manifests() -> list[pathlib.Path]:
    return sorted([*ROOT.glob("src/*/package.xml"), ROOT / "test" / "package.xml"])


def test_ruff_finds_nothing():
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_every_python_file_carries_the_copyright_header():
    files = tracked("*.py") + tracked("src/*/scripts/*") + [ROOT / "tools" / "pip-ros2" / "ros2"]
    missing = []
    for path in files:
        lines = path.read_text().splitlines()
        if lines and lines[0].startswith("#!"):
            lines = lines[1:]
        if tuple(lines[:2]) != HEADER:
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, "no copyright header: " + ", ".join(missing)


@pytest.mark.parametrize("manifest", manifests(), ids=lambda p: p.parent.name)
def test_the_manifest_is_format_3_and_complete(manifest):
    text = manifest.read_text()
    assert "package_format3.xsd" in text.split("<package", 1)[0], "no format 3 schema reference"
    root = ET.fromstring(text)                      # raises on malformed XML
    assert root.tag == "package" and root.get("format") == "3"
    for tag in ("name", "version", "description", "maintainer", "license"):
        assert (root.findtext(tag) or "").strip(), f"<{tag}> missing or empty"
    assert root.findtext("name") == manifest.parent.name or manifest.parent.name == "test"
    assert root.findtext("license") == LICENSE
    assert root.find("maintainer").get("email"), "maintainer without email"
    assert root.findtext("export/build_type") in ("ament_python", "ament_cmake")


def imported_modules(paths) -> set[str]:
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - NOT_DEPENDENCIES - {"__future__"}


@pytest.mark.parametrize("manifest", [m for m in manifests() if (m.parent / "setup.py").exists()],
                         ids=lambda p: p.parent.name)
def test_the_manifest_declares_every_import(manifest):
    root = ET.fromstring(manifest.read_text())
    name = root.findtext("name")
    declared = {e.text for e in root if e.tag in ("depend", "exec_depend")}
    for_tests = declared | {e.text for e in root if e.tag == "test_depend"}
    package = manifest.parent
    code = [p for p in package.rglob("*.py") if "test" not in p.relative_to(package).parts[:1]
            and p.name != "setup.py" and package.name != "test"]
    tests = [p for p in package.rglob("*.py") if p not in code and p.name != "setup.py"]
    for files, allowed, kind in ((code, declared, "exec_depend"), (tests, for_tests, "test_depend")):
        modules = imported_modules(files) - {name}
        unknown = sorted(m for m in modules if m not in ROSDEP)
        assert not unknown, f"imports with no known rosdep key (add them to ROSDEP here): {unknown}"
        undeclared = sorted(ROSDEP[m] for m in modules if ROSDEP[m] not in allowed)
        assert not undeclared, f"{name}/package.xml lacks <{kind}> for {undeclared}"


def test_the_core_is_ros_free():
    """piezo_hysteresis (maths, runtime, simulation) imports nothing of ROS, not even lazily."""
    core = ROOT / "src" / "piezo_hysteresis"
    imported = imported_modules([p for p in core.rglob("*.py") if p.name != "setup.py"])
    assert not imported & ROS_MODULES, sorted(imported & ROS_MODULES)
