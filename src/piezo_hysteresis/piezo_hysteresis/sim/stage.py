# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Simulated Cedrat XYZ200M stage: one MPI + creep plant per axis, amplifier and strain-gauge sensor.

Pure numpy; the ``piezo_sim`` node, the offline experiments and the mismatch diagnosis all
use this module. The plant is deliberately *richer* than the model the identifier fits
(30 play operators on a smooth weight density, 9 superposition operators, creep over 8
decades of time constants, against 11/11/11x6 in the paper-sized model), so that a good
fit is earned, not built in.

Where the default numbers come from (see also docs/stage.md):

- amplifier gain 20 and 1 kHz sampling: the paper, Sec. 5.1;
- amplifier input range +-7.5 V, i.e. +-150 V across each antagonistic pair (X, Y) -- an
  assumption: Cedrat's amplifiers for these actuators deliver up to 150 V; or, as the
  shipped unipolar option (:func:`unipolar_axes`), -1 ... 7.5 V for a -20 ... 150 V amplifier;
- stroke about 200 um peak to peak at full drive: the XYZ200M's nominal 200 um;
- sensor 0.1 V/um (+-10 V for the stroke), 16-bit converter over +-10 V (0.305 mV
  steps), white noise 0.2 mV rms = 2 nm, the paper's stated resolution;
- hysteresis about 13 % of the range for a full-range 1 Hz sine, creep about 1.5 % of the
  step per decade of time: the middle of the 10-15 % and 1-2 %/decade typical of stacked
  piezo actuators (checked by ``test_stage.py``);
- X and Y nearly point-symmetric (antagonistic pairs), Z (three actuators in parallel)
  more asymmetric.

Beyond MPI + creep, every effect of :mod:`piezo_hysteresis.physics` can be switched on
through its field below (0 = off); the mismatch diagnosis fits them with
:func:`noise_free_output`, which runs the streaming :class:`AxisPlant`'s stages once.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from piezo_hysteresis import physics
from piezo_hysteresis._checks import ModelError, finite_scalar, finite_vector
from piezo_hysteresis.model.forward import output_from_operators
from piezo_hysteresis.model.operators import creep_batch, play_and_creep_batch
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.thresholds import creep_eigenvalues, superposition_thresholds
from piezo_hysteresis.model.weights import MPIWeights
from piezo_hysteresis.physics import processors as effects

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisParameters:
    """Physical parameters of one axis. Units in the field names."""

    sample_time_s: float = 1e-3
    amplifier_gain: float = 20.0
    input_min_v: float = -7.5
    input_max_v: float = 7.5
    rest_input_v: float = 0.0          # the amplifier input before the run (moved into the range), creep settled
    stroke_um: float = 200.0           # peak-to-peak displacement at full drive, about
    # The sensor reports in output_unit (the XYZ200M's strain gauge: volts); every sensor
    # quantity below is in that unit.
    output_unit: str = "V"
    sensor_gain_per_um: float = 0.1    # [output unit / um]
    sensor_offset: float = 0.0         # reading at the displacement of the range's centre [output unit]
    sensor_noise: float = 2e-4         # rms [output unit]
    adc_bits: int = 16
    adc_min: float = -10.0             # converter range [output unit]
    adc_max: float = 10.0
    n_play: int = 30
    hysteresis_weight: float = 0.12    # play weight density alpha * exp(-r / beta)
    hysteresis_decay_v: float = 2.0    # beta
    asymmetry: float = 0.15            # 0 = point-symmetric
    stiffening: float = 0.04           # growth of the inverse-superposition slope per segment
    creep_weight: float = 0.15
    creep_eigenvalue_count: int = 8    # time constants T_s .. 10^(m-1) T_s
    seed: int = 0
    # Optional physics (effects.py), 0 = off. Output quantities are in the output unit.
    delay_s: float = 0.0
    slew_v_per_s: float = 0.0
    amplifier_cutoff_hz: float = 0.0
    rate_gain_s_per_v: float = 0.0
    long_creep_time_constant_s: float = 0.0
    long_creep_gain: float = 0.0
    resonance_hz: float = 0.0
    damping_ratio: float = 0.7          # used only with resonance_hz > 0
    saturation_limit: float = 0.0      # |reading - offset| at the end stop [output unit]
    coupling_gain: float = 0.0          # times the displacement of coupling_axis
    coupling_axis: str = ""
    drift_per_s: float = 0.0           # [output unit / s]

    def __post_init__(self):
        for name in ("sample_time_s", "amplifier_gain", "stroke_um", "sensor_gain_per_um"):
            if finite_scalar(getattr(self, name), name) <= 0:
                raise ModelError(f"{name} must be > 0")
        if not finite_scalar(self.input_min_v, "input_min_v") < finite_scalar(self.input_max_v, "input_max_v"):
            raise ModelError("input_min_v must be < input_max_v")
        if not finite_scalar(self.adc_min, "adc_min") < finite_scalar(self.adc_max, "adc_max"):
            raise ModelError("adc_min must be < adc_max")
        if finite_scalar(self.sensor_noise, "sensor_noise") < 0:
            raise ModelError("sensor_noise must be >= 0")
        if not self.output_unit:
            raise ModelError("output_unit must not be empty")
        if not 1 <= int(self.adc_bits) <= 32:
            raise ModelError("adc_bits must be within 1..32")
        for name in ("delay_s", "slew_v_per_s", "amplifier_cutoff_hz", "rate_gain_s_per_v",
                     "long_creep_time_constant_s", "resonance_hz", "damping_ratio", "saturation_limit"):
            if finite_scalar(getattr(self, name), name) < 0:
                raise ModelError(f"{name} must be >= 0 (0 switches the effect off), got {getattr(self, name)!r}")
        for name in ("rest_input_v", "sensor_offset", "long_creep_gain", "coupling_gain", "drift_per_s"):
            finite_scalar(getattr(self, name), name)
        if self.resonance_hz > 0 and self.damping_ratio <= 0:
            raise ModelError("damping_ratio must be > 0 with resonance_hz > 0")
        if self.long_creep_gain and not self.long_creep_time_constant_s > 0:
            raise ModelError("long_creep_gain needs long_creep_time_constant_s > 0")
        if self.coupling_gain and self.coupling_axis not in AXES:
            raise ModelError(f"coupling_gain needs coupling_axis among {AXES}, got {self.coupling_axis!r}")


DEFAULT_AXES = {
    "x": AxisParameters(seed=1),
    "y": AxisParameters(seed=2, hysteresis_weight=0.11, asymmetry=0.12, creep_weight=0.14),
    "z": AxisParameters(seed=3, hysteresis_weight=0.13, asymmetry=0.5, creep_weight=0.17, stroke_um=180.0),
}


def unipolar(p: AxisParameters, input_range_v: tuple[float, float] = (-1.0, 7.5), sensor_offset_um: float = 120.0,
             rest_input_v: float | None = None) -> AxisParameters:
    """The same actuator behind a unipolar amplifier, with a sensor reading micrometres.

    The amplifier input range becomes ``input_range_v`` (default -1 ... 7.5 V, i.e. -20 ...
    150 V at gain 20); the hysteresis and creep are those of ``p`` with every voltage
    scaled by the ratio of the half-spans (the play density's decay included), so the stage
    is an exact scaled copy of ``p`` about the centre of its range. The sensor reads the
    displacement in um with an offset (``sensor_offset_um`` at the range's centre, so 0 lies
    outside the readings), the same 2 nm rms noise and a 16-bit converter over the stroke
    about the offset (the bipolar sensor's +-10 V: the same 3 nm step). Before the run the
    amplifier holds ``rest_input_v`` (default: the centre of the range, the working point a
    lab sets and lets creep settle at; 0 V is the other common start).
    """
    lo, hi = input_range_v
    scale = 0.5 * (hi - lo) / (0.5 * (p.input_max_v - p.input_min_v))
    rest = 0.5 * (lo + hi) if rest_input_v is None else float(rest_input_v)
    return replace(p, input_min_v=float(lo), input_max_v=float(hi), rest_input_v=rest,
                   hysteresis_decay_v=p.hysteresis_decay_v * scale,
                   output_unit="um", sensor_gain_per_um=1.0, sensor_offset=float(sensor_offset_um),
                   sensor_noise=p.sensor_noise / p.sensor_gain_per_um,
                   adc_min=float(sensor_offset_um) + p.adc_min / p.sensor_gain_per_um,
                   adc_max=float(sensor_offset_um) + p.adc_max / p.sensor_gain_per_um)


UNIPOLAR_AXES = {axis: unipolar(p) for axis, p in DEFAULT_AXES.items()}
#: The stage variants a node or an offline run can start from (``amplifier`` parameter).
AMPLIFIERS = {"bipolar": DEFAULT_AXES, "unipolar": UNIPOLAR_AXES}


def rest_input(p: AxisParameters) -> float:
    """The amplifier input before the first command, ``rest_input_v`` moved into the input range [V]."""
    return min(max(float(p.rest_input_v), p.input_min_v), p.input_max_v)


def plant_weights(p: AxisParameters) -> MPIWeights:
    """The axis' MPI plant from x [V at the amplifier input] to displacement [um].

    Its operators are referred to the centre of the amplifier's input range (0 for the
    bipolar default) with thresholds up to the half-span, and its displacement is 0 there.
    """
    half = 0.5 * (p.input_max_v - p.input_min_v)
    r_h = np.arange(p.n_play) / p.n_play * half
    play = np.concatenate([[1.0], p.hysteresis_weight * np.exp(-r_h[1:] / p.hysteresis_decay_v)])
    half_stroke = p.stroke_um / 2
    # Forward gain so that full drive reaches about half the stroke (play sum at the half-span).
    gain = half_stroke / (half * play.sum() - np.sum(play * r_h))
    l = 4  # noqa: E741 -- the paper's symbol: 2l + 1 superposition slopes
    steps = np.arange(1, l + 1)
    slopes = np.concatenate([(1 + p.stiffening * steps[::-1] * (1 - p.asymmetry)), [1.0],
                             1 + p.stiffening * steps * (1 + p.asymmetry)]) / gain
    sup = np.empty(2 * l + 1)
    sup[l] = slopes[l]
    sup[l + 1:] = np.diff(slopes[l:])
    sup[:l] = np.diff(slopes[:l + 1][::-1])[::-1]
    r_k = np.array([0.0, 0.2, 0.4, 0.6]) * half
    structure = ModelStructure(
        play_thresholds=r_h,
        superposition_thresholds=superposition_thresholds(l, -1.1 * half_stroke, 1.1 * half_stroke),
        creep_thresholds=r_k,
        creep_eigenvalues=creep_eigenvalues(p.creep_eigenvalue_count, p.sample_time_s),
        sample_time=p.sample_time_s,
        output_unit="um",
        input_range=(p.input_min_v, p.input_max_v),
        output_range=(-1.1 * half_stroke, 1.1 * half_stroke),
    )
    creep = p.creep_weight * np.array([1.0, 0.6, 0.3, 0.1])
    return MPIWeights(structure, play, sup, creep).validate()


def _chain(p: AxisParameters, side: str) -> list:
    """The processors the registered effects switched on in ``p`` run on ``side`` ("input":
    the command, "output": the displacement [um]), in signal order (``Effect.stage_chain``).
    """
    rest = rest_input(p)
    on = [(e.stage_chain[1], e, values) for e in physics.registered()
          if e.stage_chain and e.stage_chain[0] == side and (values := e.stage_values(p)) is not None]
    return [e.stage_processor(values, p, rest) for _, e, values in sorted(on, key=lambda item: item[0])]


def input_chain(p: AxisParameters) -> list:
    """Processors between the commanded drive and the actuator (amplifier side), in order.

    Each starts at rest at :func:`rest_input`.
    """
    return _chain(p, "input")


def output_chain(p: AxisParameters) -> list:
    """Processors on the actuator displacement [um] (mechanics side), in order."""
    return _chain(p, "output")


def applied_drive(p: AxisParameters, x: np.ndarray) -> np.ndarray:
    """What reaches the actuator for the command x, from rest: clipped, then the input chain."""
    return _through(input_chain(p), np.clip(finite_vector(x, "drive x"), p.input_min_v, p.input_max_v))


def _through(chain: list, u: np.ndarray) -> np.ndarray:
    """``u`` through the processors of a chain, in order."""
    for stage in chain:
        u = stage(u)
    return u


def operator_outputs(p: AxisParameters, weights: MPIWeights, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Play and creep operator outputs for the applied drive, from rest; shapes (N, n_H), (N, n_K)."""
    return AxisPlant(p, weights).operators(drive)


def noise_free_output(p: AxisParameters, x: np.ndarray, operators=None, coupled_um: np.ndarray | None = None,
                      weights: MPIWeights | None = None, fast: bool = False) -> np.ndarray:
    """Sensor reading [V] without noise and converter for the command x, from rest; shape (N,).

    The streaming :class:`AxisPlant`'s stages run once over the whole signal. ``operators``
    (from :func:`operator_outputs`) may be passed to skip their computation when only the
    weights or the output-side effects change (the diagnosis' fits do that); ``fast`` is
    passed to :func:`~piezo_hysteresis.model.forward.output_from_operators`.
    """
    plant = AxisPlant(p, weights)
    if operators is None:
        operators = plant.operators(plant.drive(x))
    return plant.reading(plant.mechanics(*operators, coupled_um=coupled_um, fast=fast))


class AxisPlant:
    """One stage axis: amplifier saturation, MPI + creep actuator, strain-gauge sensor.

    ``run(x)`` advances the axis by ``len(x)`` samples and returns the position [m] and
    the sensor reading [output unit]; the noise generator is seeded, so equal inputs from equal
    seeds give equal outputs. The optional effects of ``params`` are applied in the order
    of :mod:`piezo_hysteresis.physics`, with their state carried across calls. The
    stages -- :meth:`drive`, :meth:`operators`, :meth:`mechanics`, :meth:`reading` -- are
    also what the batch functions (:func:`noise_free_output`) run: one pipeline.

    Parameters
    ----------
    params : AxisParameters
    weights : MPIWeights, optional
        The actuator's weights; :func:`plant_weights` of ``params`` if omitted (the
        diagnosis passes fitted ones).
    """

    def __init__(self, params: AxisParameters = AxisParameters(), weights: MPIWeights | None = None):
        self.params = params
        self._inputs = input_chain(params)
        self.weights = plant_weights(params) if weights is None else weights
        s = self.weights.structure
        self.state = OperatorState.relaxed(s, rest_input(params))
        self._rng = np.random.default_rng(params.seed)
        self.quantum = (params.adc_max - params.adc_min) / 2**int(params.adc_bits)
        self._outputs = output_chain(params)
        self._rate_play = (effects.RateDependentPlay(s.play_thresholds, params.rate_gain_s_per_v, params.sample_time_s,
                                                     self.state.play, rest_input(params) - s.input_centre)
                           if params.rate_gain_s_per_v > 0 else None)
        self._drift = effects.Drift(params.drift_per_s, params.sample_time_s) if params.drift_per_s else None

    def resume(self, state: OperatorState, last_input: float) -> None:
        """Continue from ``state`` (the operators' state after the input ``last_input`` [V]), e.g. a
        record kept across a restart. The optional effects' own state starts from rest.
        """
        self.state = state.copy().check(self.weights.structure)
        if self._rate_play is not None:
            self._rate_play.state = self.state.play.copy()
            self._rate_play.last = float(last_input) - self.weights.structure.input_centre

    @property
    def nominal_gain(self) -> float:
        """Datasheet gain from x [V] to the sensor [output unit / V]: full stroke over the full input range."""
        p = self.params
        return p.stroke_um * p.sensor_gain_per_um / (p.input_max_v - p.input_min_v)

    @property
    def centre_reading(self) -> float:
        """Noise-free reading at the centre of the input range from rest [output unit]: the sensor offset."""
        return self.params.sensor_offset

    def clip_input(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.params.input_min_v, self.params.input_max_v)

    # the pipeline, stage by stage ----------------------------------------------------
    def drive(self, x: np.ndarray) -> np.ndarray:
        """What reaches the actuator for the commands x [V]: clipped, then the input chain; shape (N,)."""
        return _through(self._inputs, self.clip_input(finite_vector(x, "drive x")))

    def operators(self, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Play and creep operator outputs for the drive (Eq. 1, 4); shapes (N, n_H), (N, n_K).

        Advances the operator state.
        """
        s = self.weights.structure
        u = np.asarray(drive, dtype=np.float64) - s.input_centre
        if self._rate_play is None:
            plays, creeps, play_state, creep_state = play_and_creep_batch(
                u, s.play_thresholds, s.creep_thresholds, s.creep_gains, self.state.play, self.state.creep)
        else:
            plays = self._rate_play(u)
            creeps, creep_state = creep_batch(u, s.creep_thresholds, s.creep_gains, self.state.creep)
            play_state = self._rate_play.state.copy()
        self.state = OperatorState(play_state, creep_state)
        return plays, creeps

    def mechanics(self, plays: np.ndarray, creeps: np.ndarray, coupled_um: np.ndarray | None = None,
                  fast: bool = False) -> np.ndarray:
        """Displacement [um] from the operator outputs: Eq. (5), then the output chain and coupling.

        ``coupled_um`` is the displacement of ``coupling_axis`` over the same samples (used
        only when ``coupling_gain`` is set).
        """
        y_um = _through(self._outputs, output_from_operators(self.weights, plays, creeps, fast=fast))
        if self.params.coupling_gain and coupled_um is not None:
            y_um = y_um + self.params.coupling_gain * finite_vector(coupled_um, "coupled displacement",
                                                                    length=y_um.shape[0])
        return y_um

    def reading(self, y_um: np.ndarray) -> np.ndarray:
        """Noise-free sensor reading [output unit]: gain, offset, drift."""
        p = self.params
        v = y_um * p.sensor_gain_per_um + p.sensor_offset
        return v if self._drift is None else self._drift(v)

    def displacement_um(self, x: np.ndarray, coupled_um: np.ndarray | None = None) -> np.ndarray:
        """Noise-free displacement for the drive x; advances the plant state."""
        return self.mechanics(*self.operators(self.drive(x)), coupled_um=coupled_um)

    def sensor(self, y_um: np.ndarray) -> np.ndarray:
        """Sensor reading [output unit]: :meth:`reading`, white noise, converter range and
        quantisation (levels at multiples of the converter step).
        """
        p = self.params
        v = self.reading(y_um) + p.sensor_noise * self._rng.standard_normal(y_um.shape)
        v = np.clip(v, p.adc_min, p.adc_max - self.quantum)
        return np.round(v / self.quantum) * self.quantum

    def run(self, x: np.ndarray, coupled_um: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance by len(x) samples; returns (position [m], sensor [output unit]), each shape (N,)."""
        y_um = self.displacement_um(x, coupled_um)
        return y_um * 1e-6, self.sensor(y_um)


class Stage:
    """The three-axis XYZ200M: independent axes (cross-coupling is an optional effect).

    ``amplifier`` picks the defaults when ``axes`` is not given: "bipolar" (+-7.5 V, sensor
    volts about 0) or "unipolar" (-1 ... 7.5 V, sensor in um with an offset).
    """

    def __init__(self, axes: dict[str, AxisParameters] | None = None, seed: int | None = None,
                 amplifier: str = "bipolar"):
        if amplifier not in AMPLIFIERS:
            raise ModelError(f"amplifier {amplifier!r}: choose one of {', '.join(AMPLIFIERS)}")
        params = dict(AMPLIFIERS[amplifier] if axes is None else axes)
        if seed is not None:
            params = {name: replace(p, seed=p.seed + 1000 * seed) for name, p in params.items()}
        unknown = set(params) - set(AXES)
        if unknown:
            raise ModelError(f"unknown axes {sorted(unknown)}; the stage has {AXES}")
        self.axes = {name: AxisPlant(p) for name, p in params.items()}

    def __getitem__(self, axis: str) -> AxisPlant:
        try:
            return self.axes[axis]
        except KeyError:
            raise ModelError(f"no axis {axis!r}; the stage has {sorted(self.axes)}") from None
