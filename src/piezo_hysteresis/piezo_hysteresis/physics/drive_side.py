# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Effects on the drive, between the command and the actuator: the amplifier's delay,
bandwidth and slew limit, and hysteresis that widens with the drive rate.
"""
from __future__ import annotations

import numpy as np

from . import processors

from . import estimates
from .base import Context, Effect, Param, grid


class DriveProcessor(Effect):
    """A drive transform run by one processor of the stage, ``processor(value of key, sample
    time, at rest at)``: the same processor in the diagnosis and on the simulated stage.
    """

    acts_on = "drive"
    processor: type

    def on_drive(self, values, c, x):
        return self.processor(values[self.key], c.sample_time, initial=float(x[0]))(x)

    def stage_processor(self, values, p, rest):
        return self.processor(values[self.key], p.sample_time_s, rest)


class TimeDelay(DriveProcessor):
    """``v(k) = x(k - tau / T_s)``: transport and conversion delay [s]."""

    name = "time_delay"
    keys = ("delay_s",)
    key = "delay_s"
    processor = processors.TimeDelay
    stage_fields = {"delay_s": "delay_s"}
    dynamics_fields = {"delay_s": "delay_s"}
    stage_chain = ("input", 0)
    linear = pure_delay = shift = apart = True
    separating_drives = {
        "amplifier_bandwidth": "a drive with two frequencies (or a chirp) or a step: a delay shifts every "
                               "frequency by the same time, a low-pass lags the higher one more and rounds a step",
        "actuator_dynamics": "a step: a resonance rings after it, a delay does not",
        "rate_dependent_hysteresis": "the same amplitude at two frequencies: a delay's loop widening grows in "
                                     "proportion, rate-dependent hysteresis' does not",
    }

    def params(self, c: Context) -> list[Param]:
        return [Param("delay_s", 0.05 * c.sample_time, 50 * c.sample_time, log=True)]

    def starts(self, c: Context) -> list[dict]:
        return grid(delay_s=np.array([0.5, 2.0, 6.0, 20.0]) * c.sample_time)

    def estimates(self, c: Context) -> list[dict]:
        tau = estimates.delay_s(c)
        return [{"delay_s": tau}] if tau else []


class AmplifierBandwidth(DriveProcessor):
    """The amplifier's first-order low-pass ``1 / (1 + s / (2 pi f_c))`` (bilinear, prewarped)."""

    name = "amplifier_bandwidth"
    keys = ("cutoff_hz",)
    key = "cutoff_hz"
    processor = processors.FirstOrderLowPass
    stage_fields = {"cutoff_hz": "amplifier_cutoff_hz"}
    dynamics_fields = {"cutoff_hz": "amplifier_cutoff_hz"}
    stage_chain = ("input", 2)
    linear = True
    separating_drives = {
        "actuator_dynamics": "a step: second-order dynamics overshoot or ring, a first-order low-pass rises "
                             "monotonically",
        "slew_rate_limit": "moves of one rate at two amplitudes: a slew limit bites only above its rate, a "
                           "low-pass at any amplitude",
        "rate_dependent_hysteresis": "the same amplitude at two frequencies: rate-dependent hysteresis widens the "
                                     "loop, a low-pass also shifts its phase",
    }

    def params(self, c):
        return [Param("cutoff_hz", 0.2 / c.duration, 0.45 / c.sample_time, log=True)]

    def starts(self, c):
        return grid(cutoff_hz=np.array([0.002, 0.01, 0.05, 0.2]) / c.sample_time)

    def estimates(self, c):
        fc = estimates.low_pass_cutoff_hz(c)
        return [{"cutoff_hz": fc}] if fc else []


class SlewRateLimit(DriveProcessor):
    """The amplifier's current limit: the drive moves at most ``s`` V/s."""

    name = "slew_rate_limit"
    keys = ("slew_v_per_s",)
    key = "slew_v_per_s"
    processor = processors.SlewRateLimit
    stage_fields = {"slew_v_per_s": "slew_v_per_s"}
    stage_chain = ("input", 1)

    def params(self, c):
        return [Param("slew_v_per_s", 0.02 * c.max_rate, 1.2 * c.max_rate, log=True)]

    def starts(self, c):
        return grid(slew_v_per_s=np.array([0.3, 0.7, 0.95]) * c.max_rate)


class RateDependentHysteresis(Effect):
    """Play thresholds widened with the drive rate, ``r_i (1 + c |dx/dt|)`` in Eq. (1)."""

    name = "rate_dependent_hysteresis"
    keys = ("rate_gain_s_per_v",)
    key = "rate_gain_s_per_v"
    acts_on = "thresholds"
    stage_fields = {"rate_gain_s_per_v": "rate_gain_s_per_v"}

    # Scaled by the rate of the moves: a widening at the rate of a step is no hysteresis.
    def params(self, c):
        return [Param("rate_gain_s_per_v", 1e-5 / c.rate_scale, 10.0 / c.rate_scale, log=True)]

    def starts(self, c):
        return grid(rate_gain_s_per_v=np.array([0.003, 0.03, 0.3]) / c.rate_scale)
