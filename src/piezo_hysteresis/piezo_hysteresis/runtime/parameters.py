# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Node parameters as data: names, defaults, ranges and descriptions, plus their validation.

ROS-free: the nodes declare these through ``piezo_ros.node_support.declare``, so the specs
and the validation are tested without ROS. Each shipped YAML file sets a subset of them.
"""
from __future__ import annotations

from dataclasses import dataclass

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.thresholds import range_structure


@dataclass(frozen=True)
class Spec:
    name: str
    default: object
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple = ()
    #: Retunable while the node runs (``ros2 param set``); the others are read-only.
    live: bool = False

    def check(self, value):
        """``value`` checked against the spec; an int for a float parameter comes back as float
        (YAML and ``ros2 param set`` write 3 for 3.0).
        """
        if isinstance(self.default, bool) != isinstance(value, bool):
            raise ModelError(f"parameter {self.name}: expected {type(self.default).__name__}, got {value!r}")
        if isinstance(self.default, (int, float)) and not isinstance(self.default, bool):
            if not isinstance(value, (int, float)) or value != value:
                raise ModelError(f"parameter {self.name}: expected a number, got {value!r}")
            if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
                raise ModelError(f"parameter {self.name} = {value!r} is outside [{self.min}, {self.max}]")
        if self.choices and value not in self.choices:
            raise ModelError(f"parameter {self.name} = {value!r}; choose one of {', '.join(map(str, self.choices))}")
        if isinstance(self.default, float) and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        return value


AXIS = Spec("axis", "x", "Stage axis this node works on", choices=("x", "y", "z"))
SAMPLE_TIME = Spec("sample_time", 1e-3, "Sample time T_s [s]", 1e-5, 1.0)
FRAME_ID = Spec("frame_id", "stage", "frame_id stamped on every message")
#: The readiness handshake (node_support.ReadyAnnouncer): every loop node declares it.
READY_WHEN = Spec("ready_when", [], "Announce readiness on /loop_ready once each 'topic:n' has n peers matched to "
                  "this node's own endpoint on it ([] = at once)")

#: The model structure shared by compensator and identifier (they must agree).
MODEL = (
    Spec("model.n_play", 11, "Play operators n+1, including r_H0 = 0", 1, 100),
    Spec("model.input_min", -3.0, "Operating range of the drive, lower end [V]; play thresholds "
         "r_Hi = i/(n+1) * (input_max - input_min)/2 about its centre", -1e4, 1e4),
    Spec("model.input_max", 3.0, "Operating range of the drive, upper end [V]", -1e4, 1e4),
    Spec("model.n_superposition", 11, "Inverse-superposition operators 2l+1 (odd)", 1, 101),
    Spec("model.output_min", -3.3, "Output range the superposition thresholds cover, lower end [output unit]",
         -1e12, 1e12),
    Spec("model.output_max", 3.3, "Output range, upper end [output unit]", -1e12, 1e12),
    Spec("model.output_unit", "V", "Unit of the measured output y (sensor volts V, um, nm, ...)"),
    Spec("model.offset", False, "Identify an offset weight w_0 (an output whose offset is not known)"),
    Spec("model.n_creep", 11, "Creep operators on the first n_creep play thresholds", 0, 100),
    Spec("model.n_eigenvalues", 6, "Creep eigenvalues a_j = 1/(10^(j-1) T_s)", 1, 12),
)


def structure_from(values: dict) -> ModelStructure:
    """The paper-sized structure from ``model.*`` and ``sample_time`` parameter values."""
    n_sup = int(values["model.n_superposition"])
    if n_sup % 2 != 1:
        raise ModelError(f"parameter model.n_superposition = {n_sup} must be odd")
    for name in ("input", "output"):
        lo, hi = values[f"model.{name}_min"], values[f"model.{name}_max"]
        if not lo < hi:
            raise ModelError(f"parameters model.{name}_min = {lo} and model.{name}_max = {hi}: need min < max")
    return range_structure(
        (float(values["model.input_min"]), float(values["model.input_max"])),
        (float(values["model.output_min"]), float(values["model.output_max"])),
        float(values["sample_time"]), n_play=int(values["model.n_play"]), n_superposition=n_sup,
        n_creep=int(values["model.n_creep"]), n_eigenvalues=int(values["model.n_eigenvalues"]),
        output_unit=str(values["model.output_unit"]), offset=bool(values["model.offset"]))


def checked_changes(specs, changes: dict) -> tuple[dict, str | None]:
    """``{name: value}`` of a parameter change request, checked against ``specs``.

    Returns the checked values, or the reason the request is refused (a parameter that is
    not retunable, a wrong type, a value out of range): the whole request is then refused.
    """
    by_name = {spec.name: spec for spec in specs}
    out = {}
    for name, value in changes.items():
        spec = by_name.get(name)
        if spec is None:
            return {}, f"{name} is not a parameter of this node"
        if not spec.live:
            return {}, f"{name} is fixed while the node runs (retunable: {', '.join(s.name for s in specs if s.live)})"
        try:
            out[name] = spec.check(value)
        except ModelError as exc:
            return {}, str(exc)
    return out, None
