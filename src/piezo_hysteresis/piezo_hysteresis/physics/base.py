# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What a physical effect is, and the registry of them.

An :class:`Effect` says everything the project knows about one piece of stage physics the
MPI model leaves out: its parameters with their physical ranges and search scales
(:class:`Param`), what it does to the drive or to the output, model-free estimates of its
parameters from a recording, where it shows and which drive tells it from its look-alikes,
the simulated stage's fields behind it, and whether the compensator inverts it. The simulated
stage, the diagnosis' candidates, the experiment design and the compensator's dynamics all
read the registry (:func:`register`, :func:`registered`), so a new effect is one class and
one registration.
"""
from __future__ import annotations

import contextlib
import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True, eq=False)
class Context:
    """What an effect's ranges, starts and estimates need to know about a recording.

    The arrays are the training part's (the held-out part must not steer a fit).
    """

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
    reading: np.ndarray | None = None      # (n_train,) the recorded output
    nominal: np.ndarray | None = None      # (n_train,) the nominal prediction of it

    @property
    def rate_scale(self) -> float:
        """The rate rate-dependent hysteresis is scaled by: the moves', or the fastest's."""
        return self.move_rate or self.max_rate

    @functools.cached_property
    def spectra(self):
        """The training part's Welch spectra (:class:`.estimates.Spectra`, or None), computed once
        for every effect's estimates.
        """
        from .estimates import spectra
        return spectra(self.reading, self.nominal, self.sample_time)


@dataclass(frozen=True)
class Param:
    """A free parameter: its physical range, and whether it is searched on a log scale."""

    key: str
    lower: float
    upper: float
    log: bool = False

    def to_z(self, v: float) -> float:
        return math.log(v) if self.log else v

    def from_z(self, z: float) -> float:
        return math.exp(z) if self.log else z


def grid(**axes) -> list[dict]:
    """Every combination of the values of ``axes`` (key -> values), as dicts."""
    keys = list(axes)
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    return [dict(zip(keys, map(float, vals))) for vals in zip(*(m.ravel() for m in mesh))]


class Effect:
    """One physical effect. Subclasses set the class attributes and override what applies.

    Attributes
    ----------
    name : str
        How reports, ``dynamics.yaml`` and the studies name it.
    keys : tuple of str
        Its parameters, as reported; ``key`` the one the studies score.
    acts_on : str
        ``"drive"`` (a transform of the command before the actuator, :meth:`on_drive`),
        ``"thresholds"`` (inside the hysteresis: the play thresholds) or ``"output"``
        (on the displacement or the reading, :meth:`on_output`).
    stage_fields : dict
        key -> the :class:`~piezo_hysteresis.sim.stage.AxisParameters` field behind it
        (empty: the simulated stage does not have it).
    linear : bool
        A linear time-invariant transform of the drive (it commutes with a linear stage).
    pure_delay : bool
        A shift in time: a time-invariant stage's output is shifted alike.
    shift, apart : bool
        On a simulation that is a measurement: the effect moves the run's noise with it
        (``shift``); it is a change a second run of one actuator does not make, fitted beside
        the offset and gain alone unless more directions earn their keep (``apart``).
    dynamics_fields : dict
        key -> the compensator's :class:`~piezo_hysteresis.model.dynamics.Dynamics` field, for
        the effects it inverts (empty: not inverted).
    separating_drives : dict
        Another effect's name -> the drive that tells the two apart.
    """

    name: ClassVar[str]
    keys: ClassVar[tuple[str, ...]]
    key: ClassVar[str]
    acts_on: ClassVar[str]
    stage_fields: ClassVar[dict] = {}
    linear: ClassVar[bool] = False
    pure_delay: ClassVar[bool] = False
    shift: ClassVar[bool] = False
    apart: ClassVar[bool] = False
    dynamics_fields: ClassVar[dict] = {}
    separating_drives: ClassVar[dict] = {}
    #: Where the simulated stage runs it as a processor, in signal order: ("input", position) on
    #: the command, ("output", position) on the displacement; None where the stage runs it
    #: otherwise (inside the operators, on the sensor, across axes) or not at all.
    stage_chain: ClassVar[tuple[str, int] | None] = None

    @property
    def side(self) -> str:
        """"drive" or "output" (the report's word): where the effect acts."""
        return "output" if self.acts_on == "output" else "drive"

    def params(self, c: Context) -> list[Param]:
        """Its free parameters, ranges from the recording's scales."""
        raise NotImplementedError

    def starts(self, c: Context) -> list[dict]:
        """Fixed starts across its range (the fit also scans the whole range)."""
        return [{p.key: math.sqrt(p.lower * p.upper) if p.log else 0.5 * (p.lower + p.upper)
                 for p in self.params(c)}]

    def estimates(self, c: Context) -> list[dict]:
        """Model-free estimates of its parameters from the recording (extra starts); none by default."""
        return []

    def unavailable(self, c: Context) -> str:
        """Why it cannot be tried on this recording, or ""."""
        return ""

    def evidence(self, values: dict, c: Context):
        """Where the held-out part must show it: (drive phase, seconds needed), ("band", (lo,
        hi) Hz), or None (anywhere).
        """
        return None

    def on_drive(self, values: dict, c: Context, x: np.ndarray) -> np.ndarray:
        """(n,) ``E_theta[x]``: the drive through the effect, at rest at ``x[0]`` before (drive side)."""
        raise NotImplementedError(f"{self.name} is no transform of the drive")

    def on_output(self, values: dict, c: Context, y: np.ndarray) -> np.ndarray:
        """(n,) ``O_theta[y] - y``: the change it makes to an output ``y`` in the recording's frame."""
        raise NotImplementedError(f"{self.name} does not act on the output")

    def stage_processor(self, values: dict, p, rest: float):
        """The simulated stage's stateful, chunk-invariant processor for ``values`` on stage ``p``
        (AxisParameters), at rest at ``rest`` [V] on the input side.
        """
        raise NotImplementedError(f"the simulated stage runs no processor for {self.name}")

    def stage_values(self, p) -> dict | None:
        """Its parameters on the simulated stage ``p`` (AxisParameters), or None where it is off there."""
        if not self.stage_fields:
            return None
        values = {k: float(getattr(p, f)) for k, f in self.stage_fields.items()}
        return values if values[self.key] else None


_REGISTRY: dict[str, Effect] = {}


def register(effect: Effect) -> Effect:
    """Add ``effect`` (an instance) to the effects the project knows; returns it. A name taken
    by another effect is refused.
    """
    if not isinstance(effect, Effect):
        raise TypeError(f"register takes an Effect instance, got {effect!r}")
    if effect.name in _REGISTRY and _REGISTRY[effect.name] is not effect:
        raise ValueError(f"an effect named {effect.name!r} is registered already")
    missing = [k for k in (effect.key, *effect.stage_fields, *effect.dynamics_fields) if k not in effect.keys]
    if missing:
        raise ValueError(f"{effect.name}: keys {missing} are not among its parameters {effect.keys}")
    if effect.acts_on not in ("drive", "thresholds", "output"):
        raise ValueError(f"{effect.name}: acts_on must be drive, thresholds or output, got {effect.acts_on!r}")
    _REGISTRY[effect.name] = effect
    return effect


def unregister(name: str) -> None:
    """Remove the effect ``name`` (a test's own effect, after the test)."""
    _REGISTRY.pop(name, None)


@contextlib.contextmanager
def registered_while(effect: Effect):
    """``effect`` registered inside the block only."""
    register(effect)
    try:
        yield effect
    finally:
        unregister(effect.name)


def registered() -> tuple[Effect, ...]:
    """Every registered effect, in registration order (the diagnosis tries them in it)."""
    return tuple(_REGISTRY.values())


def get(name: str) -> Effect:
    """The registered effect ``name``; KeyError naming the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"no effect named {name!r} (known: {', '.join(_REGISTRY)})") from None


def separating_drive(a: str, b: str) -> str:
    """The drive that tells effects ``a`` and ``b`` apart, as either of them says."""
    for first, second in ((a, b), (b, a)):
        text = _REGISTRY[first].separating_drives.get(second) if first in _REGISTRY else None
        if text:
            return text
    return "a drive with other rates and amplitudes"


def invertible() -> tuple[str, ...]:
    """The registered effects the compensator inverts (their class has ``dynamics_fields``)."""
    return tuple(e.name for e in _REGISTRY.values() if e.dynamics_fields)


def dynamics_of(effects: dict, sample_time: float):
    """The compensator's :class:`~piezo_hysteresis.model.dynamics.Dynamics` from effect names and
    keys as the diagnosis reports them (dynamics.yaml): ``time_delay.delay_s``,
    ``amplifier_bandwidth.cutoff_hz``, ``actuator_dynamics.resonance_hz`` / ``damping_ratio``,
    each through its class' ``dynamics_fields``. Other names are refused (a typo must not pass
    silently as "no dynamics").
    """
    from piezo_hysteresis._checks import ModelError
    from piezo_hysteresis.model.dynamics import Dynamics
    known = invertible()
    unknown = set(effects) - set(known)
    if unknown:
        raise ModelError(f"dynamics: unknown effects {sorted(unknown)} (known: {sorted(known)})")
    fields = {field: float(effects.get(name, {}).get(key, 0.0))
              for name in known for key, field in _REGISTRY[name].dynamics_fields.items()}
    return Dynamics(sample_time, **fields)
