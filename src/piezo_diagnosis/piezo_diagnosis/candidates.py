# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The candidate effects the diagnosis tries: what each does to the nominal prediction.

Every candidate is one registered physical effect (:mod:`piezo_hysteresis.physics`: its
parameters, ranges, starts and model-free estimates, what it does) with the way the diagnosis
judges it through a nominal. Its *signature* is the change it makes to the nominal prediction:

- a drive-side transform modifies the drive and passes it through the nominal's model of the
  stage (the MPI identified on the recording, or the surrogate of the user's simulator):
  ``N(E_theta[x]) - N(x)``; a linear one (a delay, a low-pass) commutes with a linear stage and
  filters the user's simulation itself beside what its hysteresis does not commute with
  (``Nominal.linear_drive_difference``); a pure delay delays it (``Nominal.delay_difference``);
- an effect on the play thresholds (rate-dependent hysteresis) acts inside that model;
- an output-side effect acts on the nominal prediction itself: ``O_theta[y_N] - y_N`` (on its
  noise-free surrogate where the simulation is a measurement with noise of its own:
  ``Nominal.effect_output``).

Each runs the processors the simulated stage runs, so a fitted effect written to
``sim_params.yaml`` simulates what was seen.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from piezo_hysteresis import physics
from piezo_hysteresis.physics import Context


@dataclass(frozen=True)
class Candidate:
    """A registered effect as the diagnosis tries it (:func:`of`); the backfit makes one whose
    drive transform is folded into a re-identified nominal (a signature of its own, no drive).
    """

    name: str
    side: str                                          # "drive" or "output"
    params: Callable[[Context], list]                  # -> [Param]
    starts: Callable[[Context], list]                  # -> [dict key -> value]
    signature: Callable                                # (Nominal, values, Context, n) -> (n,) change
    unavailable: Callable[[Context], str] = field(default=lambda c: "")
    key: str = ""                                      # the parameter the blind studies score
    #: Where the held-out part must show the effect, if anywhere in particular: (values, context)
    #: -> (drive phase, seconds of it needed) or ("band", (lo, hi) Hz), or None (see
    #: ``judge.phase_evidence``).
    evidence: Callable = field(default=lambda v, c: None)
    #: A drive-side effect that is a transform of the drive: (values, context, x) -> E_theta[x]
    #: (the diagnosis may re-identify the nominal on it), or None.
    drive: Callable | None = None
    #: A linear time-invariant drive transform (a delay, a low-pass): it commutes with a linear
    #: stage, so the simulation itself is filtered (``Nominal.linear_drive_difference``).
    linear: bool = False
    #: On a simulation that is a measurement, a shift of its output (it moves the run's noise
    #: with it: ``selection.relocated_noise``).
    shift: bool = False
    #: On a simulation that is a measurement, fitted and judged beside its offset and gain alone
    #: unless its other directions earn their keep (``judge.fit_apart``): a change a second run
    #: of the same actuator does not make, and that those directions would take (a shift, a clip).
    apart: bool = False


@functools.cache
def of(effect: physics.Effect) -> Candidate:
    """The candidate of a registered effect: its fixed starts and its model-free estimates (one
    per effect, so that a candidate is the same object in every round).
    """
    def starts(c):
        return [*effect.starts(c), *effect.estimates(c)]

    drive = effect.on_drive if effect.acts_on == "drive" else None
    return Candidate(effect.name, effect.side, effect.params, starts, _signature(effect), effect.unavailable,
                     key=effect.key, evidence=effect.evidence, drive=drive, linear=effect.linear, shift=effect.shift,
                     apart=effect.apart)


def _signature(effect: physics.Effect) -> Callable:
    """(nominal, values, context, n) -> (n,) the change ``effect`` makes to the nominal prediction."""
    if effect.acts_on == "drive" and effect.pure_delay:
        def signature(nominal, v, c, n):
            return nominal.delay_difference(v[effect.key] / c.sample_time, n)
    elif effect.acts_on == "drive" and effect.linear:
        def signature(nominal, v, c, n):
            return nominal.linear_drive_difference(lambda u: effect.on_drive(v, c, u), n)
    elif effect.acts_on == "drive":
        def signature(nominal, v, c, n):
            return nominal.surrogate_difference(effect.on_drive(v, c, nominal.x[:n]), n)
    elif effect.acts_on == "thresholds":
        def signature(nominal, v, c, n):
            return nominal.rate_dependent_difference(v[effect.key], n)
    else:
        def signature(nominal, v, c, n):
            return effect.on_output(v, c, nominal.effect_output[:n])
    return signature


def pool() -> list[Candidate]:
    """The candidates of every registered effect, in registration order."""
    return [of(effect) for effect in physics.registered()]


def by_name(name: str) -> Candidate:
    """The candidate of the registered effect ``name`` (KeyError naming the known ones)."""
    return of(physics.get(name))


def keys(name: str) -> tuple[str, ...]:
    """What effect ``name``'s parameters are called in report.json."""
    return tuple(physics.get(name).keys)


def stage_field(name: str, key: str) -> str | None:
    """The piezo_sim stage field behind effect ``name``'s ``key``, for sim_params.yaml, or None."""
    return physics.get(name).stage_fields.get(key)


def shifted(y: np.ndarray, samples: float) -> np.ndarray:
    """``y(k - samples)`` for a fractional number of samples: the band-limited (sinc)
    interpolation, a phase shift of the spectrum of ``y``'s even extension (continuous at
    both ends, so the shift does not wrap one end into the other).

    An all-pass: unlike linear or spline interpolation, which are low-passes of their own
    (linear interpolation damps 100 Hz at 1 kHz by 5 % at a fraction of 0.37), it leaves the
    spread of the output and of its noise the same at every fraction, so a fitted delay is
    not drawn towards half samples where interpolation would smooth a noisy simulation most.
    """
    n = y.shape[0]
    extended = np.concatenate([y, y[::-1]])
    phase = np.exp(-2j * np.pi * np.fft.rfftfreq(2 * n) * samples)
    return np.fft.irfft(np.fft.rfft(extended) * phase, 2 * n)[:n]
