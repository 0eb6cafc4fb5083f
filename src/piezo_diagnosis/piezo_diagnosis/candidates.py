# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The candidate effects the diagnosis tries: what each does to the nominal prediction.

Every candidate is one physical effect a simulation may leave out, with free parameters,
bounds from the recording (sample time, duration, fastest drive rate, output span) and
start values. Its *signature* is the change it makes to the nominal prediction:

- drive-side effects (amplifier bandwidth, slew limit) modify the drive and pass it
  through the nominal's model of the stage (the MPI identified on the recording, or the
  surrogate of the user's simulator): ``N(E_theta[x]) - N(x)``; a pure delay commutes with
  a time-invariant stage, and delays the user's simulation itself;
- rate-dependent hysteresis widens the play thresholds with the drive rate inside that model;
- output-side effects (actuator dynamics, long creep, saturation, drift, cross-coupling)
  act on the nominal prediction itself: ``O_theta[y_N] - y_N`` (on its noise-free surrogate
  where the simulation is a measurement with noise of its own: ``Nominal.effect_output``).

Each signature runs the class of :mod:`piezo_hysteresis.sim.effects` that the simulated stage
runs, so a fitted effect written to ``sim_params.yaml`` simulates what was seen; the saturation
and the coupling act in the recording's frame instead (a clip on one side of the reading, the
other axis' reading), as the stage's sensor offset and gain are not known from a recording.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from piezo_hysteresis.sim import effects


#: What each candidate's parameters are called in report.json (and the blind studies' truth),
#: and the piezo_sim stage field behind each (effect, key), for sim_params.yaml: the stage's
#: own tables, so the diagnosis and the simulator cannot name an effect differently.
KEYS: dict[str, tuple[str, ...]] = effects.EFFECT_KEYS
STAGE_FIELDS: dict[tuple[str, str], str] = effects.STAGE_FIELDS

#: Pairs that look alike on some drives, and the drive that tells them apart (docs/diagnosis.md).
SEPARATING_DRIVES = {
    frozenset({"time_delay", "amplifier_bandwidth"}):
        "a drive with two frequencies (or a chirp) or a step: a delay shifts every frequency by the same time, "
        "a low-pass lags the higher one more and rounds a step",
    frozenset({"time_delay", "actuator_dynamics"}):
        "a step: a resonance rings after it, a delay does not",
    frozenset({"amplifier_bandwidth", "actuator_dynamics"}):
        "a step: second-order dynamics overshoot or ring, a first-order low-pass rises monotonically",
    frozenset({"amplifier_bandwidth", "slew_rate_limit"}):
        "moves of one rate at two amplitudes: a slew limit bites only above its rate, a low-pass at any amplitude",
    frozenset({"rate_dependent_hysteresis", "amplifier_bandwidth"}):
        "the same amplitude at two frequencies: rate-dependent hysteresis widens the loop, a low-pass also "
        "shifts its phase",
    frozenset({"rate_dependent_hysteresis", "time_delay"}):
        "the same amplitude at two frequencies: a delay's loop widening grows in proportion, rate-dependent "
        "hysteresis' does not",
    frozenset({"long_creep", "output_drift"}):
        "a dwell after a large step and a dwell after none: creep follows the step, drift does not",
    frozenset({"saturation", "long_creep"}):
        "a hold at the largest output: saturation is flat there, creep keeps moving",
}


def separating_drive(a: str, b: str) -> str:
    """The drive that tells candidates ``a`` and ``b`` apart (:data:`SEPARATING_DRIVES`)."""
    return SEPARATING_DRIVES.get(frozenset({a, b}), "a drive with other rates and amplitudes")


@dataclass(frozen=True, eq=False)
class Context:
    """What the candidate definitions need to know about the recording."""

    sample_time: float
    duration: float
    max_rate: float          # max |dx/dt| of the drive [V/s], steps included (a slew limit's range)
    y_span: float            # peak-to-peak output
    y_min: float             # smallest and largest nominal prediction (output unit)
    y_max: float
    coupling_axis: str = ""  # another axis with a recorded output, or ""
    move_rate: float = 0.0   # the drive's fast rate outside steps (99.9 % quantile) [V/s]
    coupled: np.ndarray | None = None      # (N,) that axis' recorded output, or None
    min_creep_time_constant: float = 0.02  # [s] the nominal's shortest creep (DiagnosisConfig)


    @property
    def rate_scale(self) -> float:
        """The rate rate-dependent hysteresis is scaled by: the moves', or the fastest's."""
        return self.move_rate or self.max_rate


@dataclass(frozen=True)
class Param:
    """A free parameter: bounds, and whether it is searched on a log scale."""

    key: str
    lower: float
    upper: float
    log: bool = False

    def to_z(self, v: float) -> float:
        return math.log(v) if self.log else v

    def from_z(self, z: float) -> float:
        return math.exp(z) if self.log else z


@dataclass(frozen=True)
class Candidate:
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
    evidence: Callable | None = None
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


def _grid(**axes):
    keys = list(axes)
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    return [dict(zip(keys, map(float, vals))) for vals in zip(*(m.ravel() for m in mesh))]


def delayed(v: dict, c: Context, x: np.ndarray) -> np.ndarray:
    """The drive through a pure delay (``delay_s``), at rest at x[0] before."""
    return effects.TimeDelay(v["delay_s"], c.sample_time, initial=float(x[0]))(x)


def low_passed(v: dict, c: Context, x: np.ndarray) -> np.ndarray:
    """The drive through a first-order amplifier low-pass (``cutoff_hz``)."""
    return effects.FirstOrderLowPass(v["cutoff_hz"], c.sample_time, initial=float(x[0]))(x)


def slewed(v: dict, c: Context, x: np.ndarray) -> np.ndarray:
    """The drive through an amplifier slew-rate limit (``slew_v_per_s``)."""
    return effects.SlewRateLimit(v["slew_v_per_s"], c.sample_time, initial=float(x[0]))(x)


def _through(transform):
    """Signature of a drive-side effect over the first n samples: N(E_theta[x]) - N(x)."""
    def signature(nominal, v, c, n):
        return nominal.surrogate_difference(transform(v, c, nominal.x[:n]), n)
    return signature


def _commuting(transform):
    """Signature of a linear drive-side filter over the first n samples
    (``Nominal.linear_drive_difference``): the simulation filtered itself, beside what its
    hysteresis does not commute with.
    """
    def signature(nominal, v, c, n):
        return nominal.linear_drive_difference(lambda u: transform(v, c, u), n)
    return signature


def _delay(nominal, v, c, n):
    """Signature of a pure delay: ``nominal.delay_difference`` (a model identified on the
    recording takes the delayed drive; the user's simulation is delayed itself).
    """
    return nominal.delay_difference(v["delay_s"] / c.sample_time, n)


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


def _rate_play(nominal, v, c, n):
    return nominal.rate_dependent_difference(v["rate_gain_s_per_v"], n)


def _resonance(nominal, v, c, n):
    y0 = nominal.effect_output[:n]
    dyn = effects.SecondOrderDynamics(v["resonance_hz"], v["damping_ratio"], c.sample_time)
    return dyn(y0 - y0[0]) + y0[0] - y0


def resonance_band(resonance_hz: float, damping_ratio: float) -> tuple[float, float]:
    """Where a mode shows [Hz]: f_r / (1 + b) ... f_r (1 + b), b = max(0.3, 2 zeta) (the
    half-power width of a lightly damped peak is about 2 zeta f_r; an overdamped mode bends
    the response over an octave or more).
    """
    b = max(0.3, 2.0 * damping_ratio)
    return resonance_hz / (1.0 + b), resonance_hz * (1.0 + b)


def _long_creep(nominal, v, c, n):
    """The stage's ``effects.LongCreep`` on the nominal output, from rest at its first sample."""
    y0 = nominal.effect_output[:n]
    return effects.LongCreep(v["time_constant_s"], v["gain"], c.sample_time)(y0 - y0[0]) - (y0 - y0[0])


def _saturation(nominal, v, c, n):
    """A clip at ``limit`` on the side of the output it lies on: the level in the recording's
    frame (the stage's ``effects.Saturation`` is symmetric about the sensor offset, which the
    recording does not give; ``selection.Effect`` reports the side).
    """
    y0 = nominal.effect_output[:n]
    level = v["limit"]
    return (np.minimum(y0, level) if level > 0.5 * (c.y_min + c.y_max) else np.maximum(y0, level)) - y0


def _drift(nominal, v, c, n):
    """The stage's ``effects.Drift``: a ramp from the first sample."""
    return effects.Drift(v["drift_per_s"], c.sample_time)(np.zeros(n))


def _coupling(nominal, v, c, n):
    """The other axis' recorded output, scaled (the stage adds its displacement; the recording
    gives its reading, the same up to the sensor's gain and offset).
    """
    other = c.coupled[:n]
    return v["gain"] * (other - other.mean())


CANDIDATES: tuple[Candidate, ...] = (
    Candidate("time_delay", "drive",
              lambda c: [Param("delay_s", 0.05 * c.sample_time, 50 * c.sample_time, log=True)],
              lambda c: _grid(delay_s=np.array([0.5, 2.0, 6.0, 20.0]) * c.sample_time),
              _delay, key="delay_s", drive=delayed, shift=True, apart=True, linear=True),
    Candidate("amplifier_bandwidth", "drive",
              lambda c: [Param("cutoff_hz", 0.2 / c.duration, 0.45 / c.sample_time, log=True)],
              lambda c: _grid(cutoff_hz=np.array([0.002, 0.01, 0.05, 0.2]) / c.sample_time),
              _commuting(low_passed), key="cutoff_hz", drive=low_passed, linear=True),
    Candidate("slew_rate_limit", "drive",
              lambda c: [Param("slew_v_per_s", 0.02 * c.max_rate, 1.2 * c.max_rate, log=True)],
              lambda c: _grid(slew_v_per_s=np.array([0.3, 0.7, 0.95]) * c.max_rate),
              _through(slewed), key="slew_v_per_s", drive=slewed),
    Candidate("rate_dependent_hysteresis", "drive",
              # Scaled by the rate of the moves: a widening at the rate of a step is no hysteresis.
              lambda c: [Param("rate_gain_s_per_v", 1e-5 / c.rate_scale, 10.0 / c.rate_scale, log=True)],
              lambda c: _grid(rate_gain_s_per_v=np.array([0.003, 0.03, 0.3]) / c.rate_scale),
              _rate_play, key="rate_gain_s_per_v"),
    Candidate("actuator_dynamics", "output",
              lambda c: [Param("resonance_hz", min(2.0, 0.01 / c.sample_time), 0.45 / c.sample_time, log=True),
                         Param("damping_ratio", 0.02, 3.0, log=True)],
              lambda c: _grid(resonance_hz=np.array([0.01, 0.04, 0.15]) / c.sample_time, damping_ratio=[0.1, 0.5]),
              _resonance, key="resonance_hz",
              # A resonance rings, or answers a drive, near its own frequency; below it, it lags.
              evidence=lambda v, c: ("band", resonance_band(v["resonance_hz"], v["damping_ratio"]))),
    Candidate("long_creep", "output",
              # Slower than the nominal's fastest creep element: a faster "creep" is a lag, for
              # the delay, low-pass and resonance candidates to name.
              lambda c: [Param("time_constant_s", max(10 * c.sample_time, c.min_creep_time_constant), 3 * c.duration,
                               log=True),
                         Param("gain", -0.3, 0.3)],
              lambda c: _grid(time_constant_s=[0.01 * c.duration, 0.1 * c.duration, 0.5 * c.duration],
                              gain=[-0.003, 0.003]),
              _long_creep, key="time_constant_s",
              # Creep is the output moving on while the drive rests; under a drive that never
              # rests (a steady sine) a first-order element acts as a lag at the drive frequency.
              evidence=lambda v, c: ("dwell", v["time_constant_s"])),
    Candidate("saturation", "output",
              lambda c: [Param("limit", c.y_min - 0.05 * (c.y_max - c.y_min), c.y_max + 0.05 * (c.y_max - c.y_min))],
              lambda c: _grid(limit=[c.y_max - 0.01 * (c.y_max - c.y_min), c.y_min + 0.01 * (c.y_max - c.y_min)]),
              _saturation, key="limit", apart=True),
    Candidate("output_drift", "output",
              lambda c: [Param("drift_per_s", -c.y_span / c.duration, c.y_span / c.duration)],
              lambda c: [{"drift_per_s": 0.0}],
              _drift, key="drift_per_s"),
    Candidate("cross_coupling", "output",
              lambda c: [Param("gain", -0.5, 0.5)],
              lambda c: [{"gain": 0.0}],
              _coupling,
              unavailable=lambda c: "" if c.coupling_axis else
              "needs the output of another axis (columns x_<axis>,y_<axis>)",
              key="gain"),
)

BY_NAME = {c.name: c for c in CANDIDATES}
assert set(BY_NAME) == set(KEYS)
