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
import re

import yaml


#: The model structure compensator and identifier share. Given *after* each node's own file:
#: rcl applies a file's node sections in the order their keys first appear, so a `/**` section
#: given first (this one) would put every later `/**` value -- the stage variant's, the run's
#: `-p` overrides -- under the node's own `/**/compensator` defaults.
MODEL_FILE = ("piezo_ros", "model.yaml")
#: The stage variants; each but the default has a parameter file for every node (after each node's own).
STAGES = ("bipolar", "unipolar")


def variant_files(stage: str) -> tuple:
    """The extra parameter file of a stage variant (after each node's own, so it overrides it)."""
    if stage not in STAGES:
        raise ValueError(f"stage {stage!r}: choose one of {', '.join(STAGES)}")
    return (("piezo_ros", "unipolar.yaml"),) if stage == "unipolar" else ()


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


def _section_matches(section: str, node: str) -> bool:
    """Whether a parameter file's node key (``/**``, ``/**/compensator``, ``/x/planner``,
    ``planner``) applies to the node of fully qualified name ``node``, as rcl matches them:
    ``/**`` stands for any namespaces, ``*`` for one name token.
    """
    key = section if section.startswith("/") else "/" + section
    pattern = "".join("(/[^/]+)*" if tok == "**" else "/[^/]+" if tok == "*" else "/" + re.escape(tok)
                      for tok in key.strip("/").split("/"))
    return re.fullmatch(pattern or "/", node) is not None


def read_parameters(node: str, files) -> dict:
    """Parameters of ``node`` from ``files`` ((package, name) pairs or paths), later files winning.

    ``node`` is a fully qualified name (``/x/compensator``) or a name in the root namespace;
    every section whose key matches it (``/**``, ``/**/compensator``, ``/x/compensator``) is
    read, in file order, as rcl does.
    """
    fqn = node if node.startswith("/") else "/" + node
    values: dict = {}
    for f in files:
        path = share_file(*f) if isinstance(f, tuple) else pathlib.Path(f)
        doc = yaml.safe_load(path.read_text()) or {}
        for section, body in doc.items():
            params = (body or {}).get("ros__parameters") if isinstance(body, dict) else None
            if params and _section_matches(str(section), fqn):
                values.update(_flatten(params))
    return values


def with_defaults(specs, values: dict) -> dict:
    """``values`` completed with the defaults of ``specs`` (parameters.Spec), checked."""
    out = {}
    for spec in specs:
        out[spec.name] = spec.check(values.get(spec.name, spec.default))
    return out
