# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The architecture as imports: which package (and which layer of the core) may import which.

Every import in the packages' code counts, lazy ones inside functions too. Bottom up:

- the core, ``piezo_hysteresis``: ``model`` (the operators, Gamma and its inverse) imports
  no other layer; ``physics`` (the effects) only ``model``; ``identification`` no ``runtime``
  or ``sim``; ``runtime`` no ``sim``; the
  core imports no other package of the project and nothing of ROS;
- ``piezo_recordings`` (files) and ``piezo_diagnosis`` are ROS-free too, on the core;
- ``piezo_experiments`` (offline) on the core and the recordings, no ROS node or bring-up;
- ``piezo_ros`` (the nodes' glue), then the node packages, each on its own;
- ``piezo_bringup`` on top: nothing imports it.
"""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
ROS = {"rclpy", "rcl_interfaces", "diagnostic_msgs", "std_msgs", "builtin_interfaces", "lifecycle_msgs",
       "piezo_msgs", "piezo_ros", "launch", "launch_ros", "ament_index_python", "rosidl_runtime_py"}
NODES = {"piezo_compensator", "piezo_identifier", "piezo_sim", "trajectory_planner", "piezo_recorder"}
PROJECT = {"piezo_hysteresis", "piezo_recordings", "piezo_diagnosis", "piezo_experiments", "piezo_ros",
           "piezo_bringup", "piezo_msgs", *NODES}
#: package -> the project packages and ROS modules it may import (besides itself).
ALLOWED = {
    "piezo_hysteresis": set(),
    "piezo_recordings": {"piezo_hysteresis"},
    "piezo_diagnosis": {"piezo_hysteresis", "piezo_recordings"},
    "piezo_experiments": {"piezo_hysteresis", "piezo_recordings", "ament_index_python"},
    "piezo_ros": {"piezo_hysteresis"} | ROS,
    **{node: {"piezo_hysteresis", "piezo_recordings"} | ROS for node in NODES},
    "piezo_bringup": (PROJECT | ROS) - {"piezo_bringup"},
}
#: Within the core: layer -> the layers it must not import.
CORE_FORBIDDEN = {"model": {"physics", "identification", "runtime", "sim"},
                  "physics": {"identification", "runtime", "sim"}, "identification": {"runtime", "sim"},
                  "runtime": {"sim"}}
CORE_MODULES = {p.stem for p in (SRC / "piezo_hysteresis" / "piezo_hysteresis").iterdir()}


def code_files(package: str) -> list[pathlib.Path]:
    root = SRC / package / package
    return sorted(root.rglob("*.py"))


def imports(path: pathlib.Path) -> list[str]:
    """Every absolute module imported by ``path`` (``from a import b`` as ``a.b``: b may be a module)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out += [f"{node.module}.{a.name}" for a in node.names]
    return out


def core_layer(module: str) -> str:
    """``piezo_hysteresis.model.forward`` -> model; the package itself (its re-exports) -> "*" (every layer)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in CORE_MODULES else "*"


def test_every_package_is_in_the_table():
    packages = {p.name for p in SRC.iterdir() if (p / "setup.py").exists()}
    assert packages == set(ALLOWED)


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_the_package_imports_only_what_lies_below_it(package):
    bad = []
    for path in code_files(package):
        for module in imports(path):
            top = module.split(".")[0]
            if (top in PROJECT or top in ROS) and top != package and top not in ALLOWED[package]:
                bad.append(f"{path.relative_to(SRC)}: {module}")
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_the_core_layers_import_downwards_only():
    bad = []
    for layer, forbidden in CORE_FORBIDDEN.items():
        for path in sorted((SRC / "piezo_hysteresis" / "piezo_hysteresis" / layer).rglob("*.py")):
            for module in imports(path):
                if module.split(".")[0] != "piezo_hysteresis":
                    continue
                target = core_layer(module)
                if target in forbidden or target == "*":
                    bad.append(f"{path.relative_to(SRC)}: {module}")
    assert not bad, "core imports against its layers:\n" + "\n".join(bad)


def test_nothing_takes_a_private_name_from_another_package_or_layer():
    """``from a.b import _x`` in another package (or another layer of the core): a private
    helper used as an interface (the diagnosis took ``refine._weights_from``).
    """
    bad = []
    for package in ALLOWED:
        for path in code_files(package):
            here = core_layer("piezo_hysteresis." + path.relative_to(SRC / package / package).parts[0].removesuffix(
                ".py")) if package == "piezo_hysteresis" else package
            for node in ast.walk(ast.parse(path.read_text())):
                if not (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module):
                    continue
                top = node.module.split(".")[0]
                there = core_layer(node.module) if top == "piezo_hysteresis" else top
                private = [a.name for a in node.names if a.name.startswith("_")
                           and f"{node.module}.{a.name}".split(".")[1] not in CORE_MODULES]
                if private and top in PROJECT and there != here:
                    bad.append(f"{path.relative_to(SRC)}: from {node.module} import {', '.join(private)}")
    assert not bad, "\n".join(bad)


def _module_name(path: pathlib.Path, package: str) -> str:
    rel = path.relative_to(SRC / package).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _targets(node, here: str, is_package: bool, modules) -> list[str]:
    """The package modules an import statement loads: ``from a import b`` is ``a.b`` if that
    is a module, else ``a``; relative imports resolved against ``here``.
    """
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    module = node.module or ""
    if node.level:
        base = here.split(".") if is_package else here.split(".")[:-1]
        base = base[:len(base) - node.level + 1]
        module = ".".join(base + ([module] if module else []))
    return [f"{module}.{a.name}" if f"{module}.{a.name}" in modules else module for a in node.names]


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_no_import_circle_between_the_modules_of_a_package(package):
    """Lazy imports inside functions count too (they hide a circle, they do not break it); a
    module's own parent packages do not (Python imports them first anyway: an ``__init__``
    re-exporting its modules is the package's face, no circle).
    """
    files = {_module_name(p, package): p for p in code_files(package)}
    graph = {m: set() for m in files}
    for m, path in files.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[m].update(t for t in _targets(node, m, path.name == "__init__.py", files)
                                if t in files and t != m and not m.startswith(t + "."))
    state = {}

    def circle_from(m, trail):
        if state.get(m) == "done":
            return None
        if state.get(m) == "open":
            return trail[trail.index(m):] + [m]
        state[m] = "open"
        for n in sorted(graph[m]):
            found = circle_from(n, trail + [m])
            if found:
                return found
        state[m] = "done"
        return None
    for m in sorted(graph):
        circle = circle_from(m, [])
        assert not circle, " -> ".join(circle)
