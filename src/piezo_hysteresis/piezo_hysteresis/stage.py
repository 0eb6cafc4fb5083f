"""Simulated Cedrat XYZ200M stage: one MPI + creep plant per axis, amplifier and strain-gauge sensor.

Pure numpy; the ``piezo_sim`` node, the offline experiments and the mismatch diagnosis all
use this module. The plant is deliberately *richer* than the model the identifier fits
(30 play operators on a smooth weight density, 9 superposition operators, creep over 8
decades of time constants, against 11/11/11x6 in the paper-sized model), so that a good
fit is earned, not built in.

Where the default numbers come from (see also the README):

- amplifier gain 20 and 1 kHz sampling: the paper, Sec. 5.1;
- amplifier input range +-7.5 V, i.e. +-150 V across each antagonistic pair (X, Y) -- an
  assumption: Cedrat's amplifiers for these actuators deliver up to 150 V;
- stroke about 200 um peak to peak at full drive: the XYZ200M's nominal 200 um;
- sensor 0.1 V/um (+-10 V for the stroke), 16-bit converter over +-10 V (0.305 mV
  steps), white noise 0.2 mV rms = 2 nm, the paper's stated resolution;
- hysteresis about 13 % of the range for a full-range 1 Hz sine, creep about 1.5 % of the
  step per decade of time: the middle of the 10-15 % and 1-2 %/decade typical of stacked
  piezo actuators (checked by ``test_stage.py``);
- X and Y nearly point-symmetric (antagonistic pairs), Z (three actuators in parallel)
  more asymmetric.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ._checks import ModelError, finite_scalar, finite_vector
from .forward import simulate
from .state import OperatorState
from .structure import ModelStructure
from .thresholds import creep_eigenvalues, superposition_thresholds
from .weights import MPIWeights

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisParameters:
    """Physical parameters of one axis. Units in the field names."""

    sample_time_s: float = 1e-3
    amplifier_gain: float = 20.0
    input_min_v: float = -7.5
    input_max_v: float = 7.5
    stroke_um: float = 200.0           # peak-to-peak displacement at full drive, about
    sensor_gain_v_per_um: float = 0.1
    sensor_noise_v: float = 2e-4       # rms
    adc_bits: int = 16
    adc_range_v: float = 10.0          # converter spans +-adc_range_v
    n_play: int = 30
    hysteresis_weight: float = 0.12    # play weight density alpha * exp(-r / beta)
    hysteresis_decay_v: float = 2.0    # beta
    asymmetry: float = 0.15            # 0 = point-symmetric
    stiffening: float = 0.04           # growth of the inverse-superposition slope per segment
    creep_weight: float = 0.15
    creep_eigenvalue_count: int = 8    # time constants T_s .. 10^(m-1) T_s
    seed: int = 0

    def __post_init__(self):
        for name in ("sample_time_s", "amplifier_gain", "stroke_um", "sensor_gain_v_per_um", "adc_range_v"):
            if finite_scalar(getattr(self, name), name) <= 0:
                raise ModelError(f"{name} must be > 0")
        if not self.input_min_v < self.input_max_v:
            raise ModelError("input_min_v must be < input_max_v")
        if finite_scalar(self.sensor_noise_v, "sensor_noise_v") < 0:
            raise ModelError("sensor_noise_v must be >= 0")
        if not 1 <= int(self.adc_bits) <= 32:
            raise ModelError("adc_bits must be within 1..32")


DEFAULT_AXES = {
    "x": AxisParameters(seed=1),
    "y": AxisParameters(seed=2, hysteresis_weight=0.11, asymmetry=0.12, creep_weight=0.14),
    "z": AxisParameters(seed=3, hysteresis_weight=0.13, asymmetry=0.5, creep_weight=0.17, stroke_um=180.0),
}


def plant_weights(p: AxisParameters) -> MPIWeights:
    """The axis' MPI plant from x [V at the amplifier input] to displacement [um]."""
    x_max = max(abs(p.input_min_v), abs(p.input_max_v))
    r_h = np.arange(p.n_play) / p.n_play * x_max
    play = np.concatenate([[1.0], p.hysteresis_weight * np.exp(-r_h[1:] / p.hysteresis_decay_v)])
    half_stroke = p.stroke_um / 2
    # Forward gain so that full drive reaches about half the stroke (play sum at x_max).
    gain = half_stroke / (x_max * play.sum() - np.sum(play * r_h))
    l = 4
    steps = np.arange(1, l + 1)
    slopes = np.concatenate([(1 + p.stiffening * steps[::-1] * (1 - p.asymmetry)), [1.0],
                             1 + p.stiffening * steps * (1 + p.asymmetry)]) / gain
    sup = np.empty(2 * l + 1)
    sup[l] = slopes[l]
    sup[l + 1:] = np.diff(slopes[l:])
    sup[:l] = np.diff(slopes[:l + 1][::-1])[::-1]
    r_k = np.array([0.0, 0.2, 0.4, 0.6]) * x_max
    structure = ModelStructure(
        play_thresholds=r_h,
        superposition_thresholds=superposition_thresholds(l, -1.1 * half_stroke, 1.1 * half_stroke),
        creep_thresholds=r_k,
        creep_eigenvalues=creep_eigenvalues(p.creep_eigenvalue_count, p.sample_time_s),
        sample_time=p.sample_time_s,
        output_unit="um",
    )
    creep = p.creep_weight * np.array([1.0, 0.6, 0.3, 0.1])
    return MPIWeights(structure, play, sup, creep).validate()


class AxisPlant:
    """One stage axis: amplifier saturation, MPI + creep actuator, strain-gauge sensor.

    ``run(x)`` advances the axis by ``len(x)`` samples and returns the position [m] and
    the sensor reading [V]; the noise generator is seeded, so equal inputs from equal
    seeds give equal outputs.
    """

    def __init__(self, params: AxisParameters = AxisParameters()):
        self.params = params
        self.weights = plant_weights(params)
        self.state = OperatorState.relaxed(self.weights.structure)
        self._rng = np.random.default_rng(params.seed)
        self.quantum_v = 2 * params.adc_range_v / 2**int(params.adc_bits)

    @property
    def nominal_gain(self) -> float:
        """Datasheet gain from x [V] to the sensor [V]: full stroke over the full input range."""
        p = self.params
        return p.stroke_um * p.sensor_gain_v_per_um / (p.input_max_v - p.input_min_v)

    def clip_input(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.params.input_min_v, self.params.input_max_v)

    def displacement_um(self, x: np.ndarray) -> np.ndarray:
        """Noise-free displacement for the drive x; advances the plant state."""
        x = self.clip_input(finite_vector(x, "drive x"))
        y_um, self.state = simulate(self.weights, x, self.state)
        return y_um

    def sensor(self, y_um: np.ndarray) -> np.ndarray:
        """Strain-gauge reading [V]: gain, white noise, converter range and quantisation."""
        p = self.params
        v = y_um * p.sensor_gain_v_per_um + p.sensor_noise_v * self._rng.standard_normal(y_um.shape)
        v = np.clip(v, -p.adc_range_v, p.adc_range_v - self.quantum_v)
        return np.round(v / self.quantum_v) * self.quantum_v

    def run(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance by len(x) samples; returns (position [m], sensor [V]), each shape (N,)."""
        y_um = self.displacement_um(x)
        return y_um * 1e-6, self.sensor(y_um)


class Stage:
    """The three-axis XYZ200M: independent axes (cross-coupling is an optional effect)."""

    def __init__(self, axes: dict[str, AxisParameters] | None = None, seed: int | None = None):
        params = dict(DEFAULT_AXES if axes is None else axes)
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
