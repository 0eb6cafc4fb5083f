"""The candidate effects the diagnosis tries: free parameters, bounds and start values.

Each candidate is one effect of :mod:`piezo_hysteresis.effects`, switched on in the stage
model through its :class:`~piezo_hysteresis.stage.AxisParameters` fields. Bounds come
from the recording (sample time, duration, fastest drive rate, output span), so the same
definitions serve a 1 kHz simulation and a 5 kHz lab recording.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from piezo_hysteresis.effects import EFFECT_KEYS, STAGE_FIELDS

from .model import Free


@dataclass(frozen=True)
class Context:
    """What the candidate definitions need to know about the recording."""

    sample_time: float
    duration: float
    max_rate: float          # max |dx/dt| of the drive [V/s]
    y_span: float            # peak-to-peak output
    y_peak: float            # max |y - offset| of the nominal fit (output units)
    coupling_axis: str = ""  # another axis with a recorded displacement, or ""


@dataclass(frozen=True)
class Candidate:
    name: str
    free: Callable[[Context], list]
    starts: Callable[[Context], list]
    fixed: Callable[[Context], dict] = field(default=lambda c: {})
    unavailable: Callable[[Context], str] = field(default=lambda c: "")
    #: The parameter scored in the blind study (delays: within a sample; others: 20 %).
    key: str = ""

    def report_params(self, values: dict) -> dict:
        """Stage-field values -> the effect's parameter keys (same units)."""
        return {k: float(values[STAGE_FIELDS[(self.name, k)]]) for k in EFFECT_KEYS[self.name]}


def _grid(**axes):
    keys = list(axes)
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    return [dict(zip(keys, map(float, vals))) for vals in zip(*(m.ravel() for m in mesh))]


CANDIDATES: tuple[Candidate, ...] = (
    Candidate(
        "time_delay",
        lambda c: [Free("delay_s", 0.0, 20 * c.sample_time, 0.02 * c.sample_time)],
        lambda c: _grid(delay_s=np.array([0.3, 1.0, 2.5, 6.0]) * c.sample_time),
        key="delay_s"),
    Candidate(
        "amplifier_bandwidth",
        lambda c: [Free("amplifier_cutoff_hz", 0.5, 0.5 / c.sample_time, 1.0, log=True)],
        lambda c: _grid(amplifier_cutoff_hz=np.array([0.01, 0.03, 0.1, 0.3]) / c.sample_time),
        key="cutoff_hz"),
    Candidate(
        "actuator_dynamics",
        lambda c: [Free("resonance_hz", 2.0, 0.45 / c.sample_time, 1.0, log=True),
                   Free("damping_ratio", 0.02, 3.0, 1.0, log=True)],
        lambda c: _grid(resonance_hz=np.array([0.02, 0.06, 0.15, 0.35]) / c.sample_time,
                        damping_ratio=[0.1, 0.4, 1.2]),
        key="resonance_hz"),
    Candidate(
        "rate_dependent_hysteresis",
        lambda c: [Free("rate_gain_s_per_v", 1e-4 / c.max_rate, 10.0 / c.max_rate, 1.0, log=True)],
        lambda c: _grid(rate_gain_s_per_v=np.array([0.003, 0.03, 0.3]) / c.max_rate),
        key="rate_gain_s_per_v"),
    Candidate(
        "slew_rate_limit",
        lambda c: [Free("slew_v_per_s", 0.02 * c.max_rate, 1.5 * c.max_rate, 1.0, log=True)],
        lambda c: _grid(slew_v_per_s=np.array([0.3, 0.6, 0.8, 0.95]) * c.max_rate),
        key="slew_v_per_s"),
    Candidate(
        "output_drift",
        lambda c: [Free("drift_per_s", -c.y_span / c.duration, c.y_span / c.duration,
                        1e-4 * c.y_span / c.duration)],
        lambda c: _grid(drift_per_s=[-1e-4 * c.y_span / c.duration, 1e-4 * c.y_span / c.duration]),
        key="drift_per_s"),
    Candidate(
        "long_creep",
        lambda c: [Free("long_creep_time_constant_s", 10 * c.sample_time, 3 * c.duration, 1.0, log=True),
                   Free("long_creep_gain", -0.3, 0.3, 1e-4)],
        lambda c: _grid(long_creep_time_constant_s=[30 * c.sample_time, 0.3, 3.0], long_creep_gain=[-0.003, 0.003]),
        key="time_constant_s"),
    Candidate(
        "saturation",
        lambda c: [Free("saturation_limit", 0.3 * c.y_peak, 1.2 * c.y_peak, 1e-4 * c.y_peak)],
        lambda c: _grid(saturation_limit=np.array([0.95, 0.98, 0.995]) * c.y_peak),
        key="limit"),
    Candidate(
        "cross_coupling",
        lambda c: [Free("coupling_gain", -0.5, 0.5, 1e-4)],
        lambda c: _grid(coupling_gain=[-1e-3, 1e-3]),
        fixed=lambda c: {"coupling_axis": c.coupling_axis},
        unavailable=lambda c: "" if c.coupling_axis else "needs the output of another axis (columns x_<axis>,y_<axis>)",
        key="gain"),
)

BY_NAME = {c.name: c for c in CANDIDATES}
assert set(BY_NAME) == set(EFFECT_KEYS)
