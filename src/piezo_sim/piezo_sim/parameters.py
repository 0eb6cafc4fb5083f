# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The stage node's parameters: name, default, meaning with unit, range (one home).

The node declares them (ranges as ROS parameter descriptors); ``config/stage.yaml`` gives
the shipped values. Each axis has one parameter per physical quantity, defaults from the
chosen stage variant (``piezo_hysteresis.sim.stage.AMPLIFIERS``).
"""
import dataclasses

from piezo_hysteresis.runtime.parameters import FRAME_ID, READY_WHEN, Spec
from piezo_hysteresis.sim.stage import AMPLIFIERS, AXES

SPECS = (
    FRAME_ID, READY_WHEN,
    Spec("axes", list(AXES), "Axes to simulate (subsets of x, y, z)"),
    Spec("amplifier", "bipolar", "Stage variant the axis defaults come from: bipolar (+-7.5 V, sensor "
         "volts about 0) or unipolar (-1 ... 7.5 V, sensor in um with an offset)",
         choices=tuple(AMPLIFIERS)),
    Spec("seed", 0, "Offset added to every axis' noise seed", 0, 2**31 - 1),
    Spec("max_hold_simulated", 60_000, "Longest command gap simulated as a held input [samples]",
         1, 10_000_000),
    Spec("stale_tolerance", 0.5, "A command stamped more than this before the node started is history "
         "replayed to a restarted stage, not simulated [s]", 0.0, 60.0),
    Spec("state_file", "", "The simulated actuator's state record, '{axis}' in the name replaced by the "
         "axis (memory-mapped, local disk or tmpfs), rewritten after every chunk; a stage started after "
         "its predecessor died resumes from it, as a real actuator keeps its state. Empty: none"),
    Spec("state_max_age", 10.0, "An older state record is not resumed (the run it belongs to is over) [s]",
         0.0, 1e6),
)


def axis_specs(axis: str, amplifier: str = "bipolar"):
    """One parameter per physical quantity of the axis, defaults from stage.AMPLIFIERS[amplifier]."""
    defaults = AMPLIFIERS[amplifier][axis]
    for field in dataclasses.fields(defaults):
        value = getattr(defaults, field.name)
        yield Spec(f"{axis}.{field.name}", value, f"axis {axis}: {field.name.replace('_', ' ')}")
