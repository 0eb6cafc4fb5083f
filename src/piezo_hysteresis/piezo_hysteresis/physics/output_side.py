# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Effects on the output, after the hysteresis: the actuator's mechanics and slow creep, an end
stop, the sensor's drift and another axis coupled in.

Saturation and coupling act in the recording's frame here (a clip on one side of the reading,
the other axis' reading), as a recording does not give the stage's sensor offset and gain; the
simulated stage runs them on the displacement.
"""
from __future__ import annotations

import numpy as np

from . import processors

from . import estimates
from .base import Effect, Param, grid


def resonance_band(resonance_hz: float, damping_ratio: float) -> tuple[float, float]:
    """Where a mode shows [Hz]: f_r / (1 + b) ... f_r (1 + b), b = max(0.3, 2 zeta) (the
    half-power width of a lightly damped peak is about 2 zeta f_r; an overdamped mode bends
    the response over an octave or more).
    """
    b = max(0.3, 2.0 * damping_ratio)
    return resonance_hz / (1.0 + b), resonance_hz * (1.0 + b)


class ActuatorDynamics(Effect):
    """The mechanics' mode ``w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)`` on the displacement (bilinear,
    prewarped at the resonance); unity DC gain.
    """

    name = "actuator_dynamics"
    keys = ("resonance_hz", "damping_ratio")
    key = "resonance_hz"
    acts_on = "output"
    stage_fields = {"resonance_hz": "resonance_hz", "damping_ratio": "damping_ratio"}
    dynamics_fields = {"resonance_hz": "resonance_hz", "damping_ratio": "damping_ratio"}
    stage_chain = ("output", 1)

    def params(self, c):
        return [Param("resonance_hz", min(2.0, 0.01 / c.sample_time), 0.45 / c.sample_time, log=True),
                Param("damping_ratio", 0.02, 3.0, log=True)]

    def starts(self, c):
        return grid(resonance_hz=np.array([0.01, 0.04, 0.15]) / c.sample_time, damping_ratio=[0.1, 0.5])

    def estimates(self, c):
        got = estimates.resonance(c)
        return [{"resonance_hz": got[0], "damping_ratio": got[1]}] if got else []

    def evidence(self, values, c):
        # A resonance rings, or answers a drive, near its own frequency; below it, it lags.
        return "band", resonance_band(values["resonance_hz"], values["damping_ratio"])

    def on_output(self, values, c, y):
        dyn = processors.SecondOrderDynamics(values["resonance_hz"], values["damping_ratio"], c.sample_time)
        return dyn(y - y[0]) + y[0] - y

    def stage_processor(self, values, p, rest):
        return processors.SecondOrderDynamics(values["resonance_hz"], values["damping_ratio"], p.sample_time_s)


class LongCreep(Effect):
    """A further first-order creep ``v = u + g (LP_T[u] - u)``, slower than the nominal's."""

    name = "long_creep"
    keys = ("time_constant_s", "gain")
    key = "time_constant_s"
    acts_on = "output"
    stage_fields = {"time_constant_s": "long_creep_time_constant_s", "gain": "long_creep_gain"}
    stage_chain = ("output", 0)
    separating_drives = {
        "output_drift": "a dwell after a large step and a dwell after none: creep follows the step, drift does not",
    }

    # Slower than the nominal's fastest creep element: a faster "creep" is a lag, for the
    # delay, low-pass and resonance candidates to name.
    def params(self, c):
        return [Param("time_constant_s", max(10 * c.sample_time, c.min_creep_time_constant), 3 * c.duration,
                      log=True),
                Param("gain", -0.3, 0.3)]

    def starts(self, c):
        return grid(time_constant_s=[0.01 * c.duration, 0.1 * c.duration, 0.5 * c.duration], gain=[-0.003, 0.003])

    def evidence(self, values, c):
        # Creep is the output moving on while the drive rests; under a drive that never rests
        # (a steady sine) a first-order element acts as a lag at the drive frequency.
        return "dwell", values["time_constant_s"]

    def on_output(self, values, c, y):
        """The stage's processor on the output, from rest at its first sample."""
        u = y - y[0]
        return processors.LongCreep(values["time_constant_s"], values["gain"], c.sample_time)(u) - u

    def stage_processor(self, values, p, rest):
        return processors.LongCreep(values["time_constant_s"], values["gain"], p.sample_time_s)

    def stage_values(self, p):
        values = super().stage_values(p)
        return values if values and values["gain"] else None


class Saturation(Effect):
    """A mechanical end stop: the output clipped at ``limit``."""

    name = "saturation"
    keys = ("limit",)
    key = "limit"
    acts_on = "output"
    stage_fields = {"limit": "saturation_limit"}
    stage_chain = ("output", 2)
    apart = True
    separating_drives = {
        "long_creep": "a hold at the largest output: saturation is flat there, creep keeps moving",
    }

    def params(self, c):
        margin = 0.05 * (c.y_max - c.y_min)
        return [Param("limit", c.y_min - margin, c.y_max + margin)]

    def starts(self, c):
        return grid(limit=[c.y_max - 0.01 * (c.y_max - c.y_min), c.y_min + 0.01 * (c.y_max - c.y_min)])

    def on_output(self, values, c, y):
        """A clip at ``limit`` on the side of the output it lies on (the stage's clip is
        symmetric about the sensor offset, which a recording does not give).
        """
        level = values["limit"]
        return (np.minimum(y, level) if level > 0.5 * (c.y_min + c.y_max) else np.maximum(y, level)) - y

    def stage_processor(self, values, p, rest):
        # |reading - offset| at the stop, on the displacement [um]
        return processors.Saturation(values["limit"] / p.sensor_gain_per_um)


class OutputDrift(Effect):
    """Slow additive drift of the reading (thermal), ``drift t``, independent of the drive."""

    name = "output_drift"
    keys = ("drift_per_s",)
    key = "drift_per_s"
    acts_on = "output"
    stage_fields = {"drift_per_s": "drift_per_s"}

    def params(self, c):
        return [Param("drift_per_s", -c.y_span / c.duration, c.y_span / c.duration)]

    def starts(self, c):
        return [{"drift_per_s": 0.0}]

    def on_output(self, values, c, y):
        return processors.Drift(values["drift_per_s"], c.sample_time)(np.zeros(y.shape[0]))


class CrossCoupling(Effect):
    """Another axis' displacement coupled in, ``gain`` times it."""

    name = "cross_coupling"
    keys = ("gain",)
    key = "gain"
    acts_on = "output"
    stage_fields = {"gain": "coupling_gain"}

    def params(self, c):
        return [Param("gain", -0.5, 0.5)]

    def starts(self, c):
        return [{"gain": 0.0}]

    def unavailable(self, c):
        return "" if c.coupling_axis else "needs the output of another axis (columns x_<axis>,y_<axis>)"

    def on_output(self, values, c, y):
        """The other axis' recorded output, scaled (the stage adds its displacement; the
        recording gives its reading, the same up to the sensor's gain and offset).
        """
        other = c.coupled[:y.shape[0]]
        return values["gain"] * (other - other.mean())
