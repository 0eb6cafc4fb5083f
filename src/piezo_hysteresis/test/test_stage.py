# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated XYZ200M looks like a real stage: the numbers docs/stage.md quotes are measured here."""
import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.sim.stage import AXES, DEFAULT_AXES, AxisParameters, AxisPlant, Stage


def loop_width_ratio(plant, amplitude, cycles=3, freq=1.0):
    """Largest gap between falling and rising branch over the output range, last cycle of a sine."""
    ts = plant.params.sample_time_s
    t = np.arange(0, cycles / freq, ts)
    x = amplitude * np.sin(2 * np.pi * freq * t)
    y = plant.displacement_um(x)
    last = t >= (cycles - 1) / freq
    xs, ys = x[last], y[last]
    rising = np.gradient(xs) > 0
    grid = np.linspace(-0.9 * amplitude, 0.9 * amplitude, 400)
    up = np.interp(grid, *zip(*sorted(zip(xs[rising], ys[rising]))))
    down = np.interp(grid, *zip(*sorted(zip(xs[~rising], ys[~rising]))))
    return np.max(down - up) / np.ptp(ys), np.ptp(ys), ys.max(), ys.min()


def creep_per_decade(plant, step_v=3.75, seconds=100.0):
    n = int(seconds / plant.params.sample_time_s)
    y = plant.displacement_um(np.full(n, step_v))
    at = lambda s: y[int(s / plant.params.sample_time_s) - 1]  # noqa: E731
    return [(at(10 * d) - at(d)) / at(0.1) for d in (0.1, 1.0, 10.0)]


@pytest.mark.parametrize("axis", AXES)
def test_hysteresis_is_10_to_15_percent_of_the_range(axis):
    ratio, span, top, bottom = loop_width_ratio(AxisPlant(DEFAULT_AXES[axis]), 7.5)
    print(f"axis {axis}: loop width {100 * ratio:.1f} % of {span:.0f} um (+{top:.1f} / {bottom:.1f} um)")
    assert 0.10 <= ratio <= 0.15
    assert 0.85 * DEFAULT_AXES[axis].stroke_um < span < 1.1 * DEFAULT_AXES[axis].stroke_um


@pytest.mark.parametrize("axis", AXES)
def test_creep_is_1_to_2_percent_per_decade(axis):
    per_decade = creep_per_decade(AxisPlant(DEFAULT_AXES[axis]))
    print(f"axis {axis}: creep per decade (0.1-1, 1-10, 10-100 s) " + ", ".join(f"{100 * c:.2f} %" for c in per_decade))
    assert all(0.01 <= c <= 0.02 for c in per_decade)


def test_x_and_y_are_nearly_point_symmetric_z_less():
    asym = {}
    for axis in AXES:
        _, _, top, bottom = loop_width_ratio(AxisPlant(DEFAULT_AXES[axis]), 7.5)
        asym[axis] = abs(top + bottom) / (top - bottom)
    assert asym["x"] < 0.03 and asym["y"] < 0.03 and asym["z"] > asym["x"]


def test_sensor_is_quantised_noisy_and_seeded():
    a, b = AxisPlant(AxisParameters(seed=7)), AxisPlant(AxisParameters(seed=7))
    x = np.zeros(20000)
    _, ya = a.run(x)
    _, yb = b.run(x)
    np.testing.assert_array_equal(ya, yb)
    q = a.quantum
    np.testing.assert_allclose(ya / q, np.round(ya / q), atol=1e-9)
    assert 1.5e-4 < ya.std() < 3e-4            # 0.2 mV rms noise, 0.3 mV steps


def test_amplifier_input_is_clipped():
    plant = AxisPlant()
    big = plant.displacement_um(np.full(10, 50.0))
    plant2 = AxisPlant()
    limit = plant2.displacement_um(np.full(10, 7.5))
    np.testing.assert_allclose(big, limit)


def test_bad_parameters():
    with pytest.raises(ModelError, match="input_min_v"):
        AxisParameters(input_min_v=1.0, input_max_v=0.0)
    with pytest.raises(ModelError, match="no axis"):
        Stage({"x": AxisParameters()})["y"]
