# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Every shipped parameter file against the nodes' parameter lists (each package's parameters.py).

A node's own files (its config/<node>.yaml and the shared model.yaml) write out the
defaults: each value there must equal the Spec's default, so the YAML a user edits and the
node's behaviour without it are one thing. The variant files (unipolar.yaml, the stage's
coupling, the trajectory sets) change values: each must be valid for the node that reads it.
A name no node that reads the section declares is a typo, and an error.
"""
import pathlib
import re

import pytest
import yaml

from piezo_compensator.parameters import SPECS as COMPENSATOR
from piezo_identifier.parameters import SPECS as IDENTIFIER
from piezo_recorder.parameters import SPECS as RECORDER
from piezo_ros.lifecycle import AUTOSTART
from piezo_sim.parameters import SPECS as STAGE
from piezo_sim.parameters import axis_specs
from piezo_hysteresis.sim.stage import AXES
from trajectory_planner.parameters import SPECS as PLANNER

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"
MODEL_YAML = ("piezo_ros", "model.yaml")
NODES = {   # node name -> (its specs, its own files: defaults, variant files: valid values)
    "compensator": ((AUTOSTART, *COMPENSATOR), [("piezo_compensator", "compensator.yaml"), MODEL_YAML],
                    [("piezo_ros", "unipolar.yaml")]),
    "identifier": ((AUTOSTART, *IDENTIFIER), [("piezo_identifier", "identifier.yaml"), MODEL_YAML],
                   [("piezo_ros", "unipolar.yaml")]),
    "stage": ((AUTOSTART, *STAGE, *(s for a in AXES for s in axis_specs(a))), [("piezo_sim", "stage.yaml")],
              [("piezo_sim", "stage_coupled.yaml"), ("piezo_ros", "unipolar.yaml")]),
    "planner": (PLANNER, [("trajectory_planner", "planner.yaml")],
                [("trajectory_planner", p.name) for pattern in ("set*", "scan*")
                 for p in sorted((SRC / "trajectory_planner" / "config").glob(pattern))]),
    "recorder": (RECORDER, [("piezo_recorder", "recorder.yaml")], []),
}
SHIPPED = sorted({f for _, own, variants in NODES.values() for f in (*own, *variants)})


def _flatten(values: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in values.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _applies(section: str, node: str) -> bool:
    """rcl's matching of a file's node key (``/**``, ``/**/stage``, ``planner``) for a node in any namespace."""
    key = section if section.startswith("/") else "/" + section
    pattern = "".join("(/[^/]+)*" if tok == "**" else "/[^/]+" if tok == "*" else "/" + re.escape(tok)
                      for tok in key.strip("/").split("/"))
    return any(re.fullmatch(pattern, f"{ns}/{node}") for ns in ("", "/x", "/y", "/z"))


def sections(package: str, name: str):
    """(section key, flattened parameters) of one shipped file."""
    doc = yaml.safe_load((SRC / package / "config" / name).read_text()) or {}
    for key, body in doc.items():
        yield str(key), _flatten((body or {}).get("ros__parameters", {}))


def test_every_config_file_is_checked_here():
    shipped = {(p.parts[-3], p.name) for p in SRC.glob("*/config/*.yaml")}
    assert shipped == set(SHIPPED)


@pytest.mark.parametrize("package, name", SHIPPED, ids=lambda v: v)
def test_every_name_is_a_parameter_of_a_node_that_reads_it_and_every_value_is_valid(package, name):
    readers = [n for n, (_, own, variants) in NODES.items() if (package, name) in (*own, *variants)]
    for section, values in sections(package, name):
        nodes = [n for n in readers if _applies(section, n)]
        assert nodes, f"{name}: section {section} applies to no node that reads the file"
        for key, value in values.items():
            specs = [s for n in nodes for s in NODES[n][0] if s.name == key]
            assert specs, f"{name} {section}: {key} is a parameter of none of {nodes}"
            for spec in specs:
                spec.check(value)                      # raises with the reason if the value is invalid


@pytest.mark.parametrize("node", sorted(NODES))
def test_a_nodes_own_files_write_out_its_defaults(node):
    specs, own, _ = NODES[node]
    defaults = {s.name: s.default for s in specs}
    for package, name in own:
        for section, values in sections(package, name):
            if not _applies(section, node):
                continue
            for key, value in values.items():
                if key in defaults:
                    assert value == defaults[key], f"{name}: {key} = {value!r}, the node's default is {defaults[key]!r}"
