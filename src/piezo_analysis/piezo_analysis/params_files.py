# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The shipped node parameter files, read for offline runs the way the nodes read them.

A ROS parameter file maps node names (or ``/**`` for every node) to ``ros__parameters``;
nested keys are dotted parameter names (``model: {n_play: 11}`` is ``model.n_play``). An
offline run that reads the same files as the nodes uses the same numbers, so the offline
loop and the ROS loop cannot drift apart.
"""
from __future__ import annotations

import pathlib

import yaml


def share_file(package: str, name: str) -> pathlib.Path:
    """``share/<package>/config/<name>`` of an installed package (ament index)."""
    from ament_index_python.packages import get_package_share_directory
    return pathlib.Path(get_package_share_directory(package)) / "config" / name


def _flatten(values: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def read_parameters(node: str, files) -> dict:
    """Parameters of ``node`` from ``files`` ((package, name) pairs or paths), later files winning.

    Only the ``/**`` section and the node's own section are read, as rcl does.
    """
    values: dict = {}
    for f in files:
        path = share_file(*f) if isinstance(f, tuple) else pathlib.Path(f)
        doc = yaml.safe_load(path.read_text()) or {}
        for section in ("/**", node, f"/{node}"):
            params = (doc.get(section) or {}).get("ros__parameters")
            if params:
                values.update(_flatten(params))
    return values


def with_defaults(specs, values: dict) -> dict:
    """``values`` completed with the defaults of ``specs`` (parameters.Spec), checked."""
    out = {}
    for spec in specs:
        value = values.get(spec.name, spec.default)
        if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        out[spec.name] = spec.check(value)
    return out
