# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The stage physics beyond the MPI + creep model, one class per effect, and their registry.

The order of registration is the order the diagnosis tries them in; the simulated stage runs
them in signal order (``Effect.stage_chain``)::

    x -> time_delay -> slew_rate_limit -> amplifier_bandwidth -> MPI actuator
      (play thresholds widened by rate_dependent_hysteresis) -> long_creep
      -> actuator_dynamics -> saturation -> + cross_coupling -> sensor (+ output_drift)

A new effect is a subclass of :class:`Effect` and one :func:`register` of an instance.
"""
from .base import Context, Effect, Param, dynamics_of, get, grid, invertible, register, registered, registered_while, \
    separating_drive, unregister
from .drive_side import AmplifierBandwidth, RateDependentHysteresis, SlewRateLimit, TimeDelay
from .output_side import ActuatorDynamics, CrossCoupling, LongCreep, OutputDrift, Saturation, resonance_band

for _effect in (TimeDelay(), AmplifierBandwidth(), SlewRateLimit(), RateDependentHysteresis(), ActuatorDynamics(),
                LongCreep(), Saturation(), OutputDrift(), CrossCoupling()):
    register(_effect)

__all__ = ["Context", "Effect", "Param", "dynamics_of", "get", "grid", "invertible", "register", "registered",
           "registered_while", "separating_drive", "unregister", "resonance_band", "TimeDelay", "AmplifierBandwidth",
           "SlewRateLimit", "RateDependentHysteresis", "ActuatorDynamics", "LongCreep", "Saturation", "OutputDrift",
           "CrossCoupling"]
