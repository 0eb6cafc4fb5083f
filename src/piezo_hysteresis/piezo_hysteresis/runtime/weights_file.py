# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Weights files: an identified model, structure included, as versioned YAML.

Written by ``experiment recording``, the identifier node (its latest weights, every M
databases and on shutdown) and ``diagnose``; read by the compensator's ``initial_weights``
parameter, so a run starts compensated. A file that is not usable -- missing fields, a
value that is not a finite number, an unknown version, weights that break Kuhnen's
constraints -- raises :class:`WeightsFileError` with one line saying why.

Format (version 1)::

    format: piezo_mpi_weights
    version: 1
    metadata: {source: ..., created: ..., ...}      # free-form, strings and numbers
    structure:
      sample_time: 0.001                            # [s]
      output_unit: V
      input_range: [-3.0, 3.0]                      # [V]
      output_range: [-3.3, 3.3]                     # [output_unit]
      offset: false
      play_thresholds: [...]                        # [V]
      superposition_thresholds: [...]               # [output_unit]
      creep_thresholds: [...]                       # [V]
      creep_eigenvalues: [...]                      # [1/s]
    weights:
      play: [...]
      superposition: [...]
      creep: [...]
      offset: 0.0                                   # [V]

Floats are written with 17 significant digits, so a round trip is exact.
"""
from __future__ import annotations

import datetime
import os
import pathlib

import numpy as np
import yaml

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.weights import MPIWeights

FORMAT = "piezo_mpi_weights"
VERSION = 1
_STRUCTURE_ARRAYS = ("play_thresholds", "superposition_thresholds", "creep_thresholds", "creep_eigenvalues")
_WEIGHT_ARRAYS = ("play", "superposition", "creep")


class WeightsFileError(ModelError):
    """A weights file that cannot be used; the message says why in one line."""


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]


def weights_document(weights: MPIWeights, metadata: dict | None = None) -> dict:
    """The file's content as plain Python data."""
    s = weights.structure
    meta = {"created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    meta.update(metadata or {})
    return {
        "format": FORMAT, "version": VERSION, "metadata": meta,
        "structure": {"sample_time": float(s.sample_time), "output_unit": s.output_unit,
                      "input_range": list(map(float, s.input_range)), "output_range": list(map(float, s.output_range)),
                      "offset": bool(s.offset), **{name: _floats(getattr(s, name)) for name in _STRUCTURE_ARRAYS}},
        "weights": {**{name: _floats(getattr(weights, name)) for name in _WEIGHT_ARRAYS},
                    "offset": float(weights.offset)},
    }


def save_weights(path: str | os.PathLike, weights: MPIWeights, metadata: dict | None = None) -> pathlib.Path:
    """Write ``weights`` to ``path`` atomically (a temporary file renamed over it)."""
    weights.validate()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(weights_document(weights, metadata), sort_keys=False, default_flow_style=None, width=120)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("# MPI model weights (piezo_mpi), see piezo_hysteresis/runtime/weights_file.py\n" + text)
    os.replace(tmp, path)
    return path


def _need(mapping, key: str, where: str):
    if not isinstance(mapping, dict) or key not in mapping:
        raise WeightsFileError(f"{where}: missing field {key!r}")
    return mapping[key]


def _number_list(value, where: str) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise WeightsFileError(f"{where} must be a list of numbers")
    arr = np.array(value, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise WeightsFileError(f"{where} has a non-finite value")
    return arr


def _number(value, where: str) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not np.isfinite(value):
        raise WeightsFileError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def load_weights(path: str | os.PathLike) -> tuple[MPIWeights, dict]:
    """Read a weights file; returns (weights, metadata). Raises :class:`WeightsFileError`."""
    path = pathlib.Path(path)
    name = str(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise WeightsFileError(f"{name}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WeightsFileError(f"{name}: cannot be read ({exc})") from None
    except yaml.YAMLError as exc:
        raise WeightsFileError(f"{name}: not YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise WeightsFileError(f"{name}: not a weights file (format is not {FORMAT!r})")
    version = doc.get("version")
    if version != VERSION:
        raise WeightsFileError(f"{name}: version {version!r} is not known (this software reads version {VERSION})")
    st = _need(doc, "structure", name)
    w = _need(doc, "weights", name)
    try:
        x_range = _number_list(_need(st, "input_range", f"{name}: structure"), f"{name}: structure.input_range")
        y_range = _number_list(_need(st, "output_range", f"{name}: structure"), f"{name}: structure.output_range")
        offset = _need(st, "offset", f"{name}: structure")
        if not isinstance(offset, bool):
            raise WeightsFileError(f"{name}: structure.offset must be true or false")
        unit = _need(st, "output_unit", f"{name}: structure")
        if not isinstance(unit, str):
            raise WeightsFileError(f"{name}: structure.output_unit must be a string")
        structure = ModelStructure(
            *(_number_list(_need(st, k, f"{name}: structure"), f"{name}: structure.{k}") for k in _STRUCTURE_ARRAYS),
            sample_time=_number(_need(st, "sample_time", f"{name}: structure"), f"{name}: structure.sample_time"),
            output_unit=unit, input_range=tuple(x_range), output_range=tuple(y_range), offset=offset)
        weights = MPIWeights(structure,
                             *(_number_list(_need(w, k, f"{name}: weights"), f"{name}: weights.{k}")
                               for k in _WEIGHT_ARRAYS),
                             offset=_number(_need(w, "offset", f"{name}: weights"), f"{name}: weights.offset"))
        weights.validate()
    except WeightsFileError:
        raise
    except ModelError as exc:
        raise WeightsFileError(f"{name}: {exc}") from None
    meta = doc.get("metadata") or {}
    return weights, meta if isinstance(meta, dict) else {}
