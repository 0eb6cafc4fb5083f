# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Scan trajectories: the raster's lines and steps, Lissajous and spiral, refusing what the stage cannot do."""
import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.scans import (Lissajous, Raster, Samples, Spiral, check_feasible, rate_and_range,
                                            smoothed_triangle)

TS = 1e-4


def test_the_smoothed_triangle_is_the_triangle_on_its_lines_with_continuous_velocity():
    t = np.arange(200000) * TS                                   # 20 s, period 0.2 s
    sharp, smooth = smoothed_triangle(t, 0.2, 0.0), smoothed_triangle(t, 0.2, 0.02)
    phase = np.mod(t, 0.1)
    on_lines = (phase > 0.011) & (phase < 0.089)
    np.testing.assert_allclose(smooth[on_lines], sharp[on_lines], atol=1e-9)
    assert smooth.min() >= -1 and smooth.max() <= 1
    # The slope +-4/period = +-20 /s turns over 0.02 s: a deceleration of 2000 /s^2, at most
    # 0.2 /s of velocity change a sample; the sharp triangle's velocity jumps by 40 /s.
    dv = np.abs(np.diff(np.diff(smooth) / TS))
    assert np.max(dv) < 1.01 * 2000.0 * TS
    assert np.max(np.abs(np.diff(np.diff(sharp) / TS))) > 30.0


def test_a_raster_runs_its_lines_at_constant_speed_and_steps_the_slow_axis_at_the_turnarounds():
    scan = Raster(("x", "y"), (0.5, -1.0), (2.0, 1.5), TS, ramp_time=0.2, line_rate=50.0, lines=4, turnaround=0.2)
    n = int(1.0 / TS)
    v = scan.values(0, n)
    t = np.arange(n) * TS
    line = 1 / 50.0
    middle = (np.mod(t, line) > 0.25 * line) & (np.mod(t, line) < 0.75 * line) & (t > 0.25)
    speed = np.abs(np.diff(v["x"])) / TS
    np.testing.assert_allclose(speed[middle[1:]], 2 * 2.0 * 50.0, rtol=1e-6)      # 2 A per line
    levels = np.unique(np.round(v["y"][middle], 9))
    np.testing.assert_allclose(levels, -1.0 + 1.5 * np.array([-1, -1 / 3, 1 / 3, 1]), atol=1e-9)
    assert v["x"][0] == pytest.approx(0.5) and v["y"][0] == pytest.approx(-1.0)   # at rest at the centre
    # Chunks are the whole, cut anywhere.
    parts = np.concatenate([scan.values(a, b - a)["y"] for a, b in [(0, 1234), (1234, 5000), (5000, n)]])
    np.testing.assert_array_equal(parts, v["y"])


def test_a_ramped_raster_moves_the_slow_axis_at_constant_speed():
    scan = Raster(("x", "y"), (0.0, 0.0), (1.0, 1.0), TS, ramp_time=0.0, line_rate=10.0, lines=5, turnaround=0.1,
                  slow="ramp")
    y = scan.values(0, int(0.4 / TS))["y"]
    speed = np.diff(y)[int(0.02 / TS):int(0.38 / TS)] / TS
    np.testing.assert_allclose(speed, 2.0 / (4 * 0.1), rtol=1e-6)                  # 2 A over 4 lines


def test_lissajous_and_spiral_stay_inside_their_extent_and_start_at_rest():
    for scan in (Lissajous(("x", "y"), (1.0, 2.0), (0.5, 0.25), TS, start=(0.0, 0.0), frequencies=(7.0, 8.0)),
                 Spiral(("x", "y"), (1.0, 2.0), (0.5, 0.25), TS, start=(0.0, 0.0), revolutions_per_s=15.0)):
        v = scan.values(0, int(3.0 / TS))
        for a, c, amp in zip(("x", "y"), (1.0, 2.0), (0.5, 0.25)):
            late = v[a][int(1.0 / TS):]
            assert np.all(np.abs(late - c) <= amp + 1e-12) and np.ptp(late) > amp
            assert v[a][0] == 0.0 and abs(v[a][1]) < 1e-9
    spiral = Spiral(("x", "y"), (0.0, 0.0), (1.0, 1.0), TS, ramp_time=0.0, period=2.0).values(0, int(2.0 / TS))
    radius = np.hypot(spiral["x"], spiral["y"])
    assert radius[int(1.0 / TS)] == pytest.approx(1.0, abs=1e-6) and radius[0] < 0.05


def test_an_impossible_scan_is_refused_with_the_reason():
    scan = Raster(("x", "y"), (0.0, 0.0), (3.0, 3.0), 1e-3, line_rate=200.0, lines=8)
    values = scan.values(0, 2000)["x"]
    lo, hi, rate = rate_and_range(values, 1e-3)
    assert rate == pytest.approx(2 * 3.0 * 200.0, rel=0.02)
    with pytest.raises(ModelError, match="faster than the compensator's slew limit"):
        check_feasible("raster", values, 1e-3, (-10.0, 10.0), 1000.0)
    with pytest.raises(ModelError, match="outside the stage's range"):
        check_feasible("raster", values, 1e-3, (-2.0, 2.0), 0.0)
    check_feasible("raster", values, 1e-3, (-10.0, 10.0), 5000.0)
    for bad in (dict(line_rate=500.0), dict(lines=1), dict(turnaround=1.0), dict(slow="zigzag")):
        with pytest.raises(ModelError):
            Raster(("x", "y"), (0.0, 0.0), (1.0, 1.0), 1e-3, **bad)
    with pytest.raises(ModelError, match="one value per axis"):
        Lissajous(("x", "y"), (0.0,), (1.0, 1.0))
    with pytest.raises(ModelError, match="amplitudes"):
        Spiral(("x", "y"), (0.0, 0.0), (0.0, 1.0))


def test_a_users_trajectory_file_is_read_at_the_loops_sample_time(tmp_path):
    good = tmp_path / "traj.csv"
    t = 5.0 + np.arange(100) * 1e-3
    np.savetxt(good, np.column_stack([t, np.sin(t)]), delimiter=",", header="t,y", comments="")
    samples = Samples.from_csv(good, 1e-3)
    np.testing.assert_allclose(samples.chunk(0, 100), np.sin(t))
    assert samples.chunk(95, 10)[-1] == pytest.approx(np.sin(t[-1]))             # the last value held
    with pytest.raises(ModelError, match="s apart"):
        Samples.from_csv(good, 1e-4)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n0.001,2\n")
    with pytest.raises(ModelError, match="header must name t and y"):
        Samples.from_csv(bad, 1e-3)
    with pytest.raises(ModelError, match="cannot read"):
        Samples.from_csv(tmp_path / "missing.csv", 1e-3)
    nan = tmp_path / "nan.csv"
    nan.write_text("t,y\n0,1\n0.001,nan\n")
    with pytest.raises(ModelError, match="finite"):
        Samples.from_csv(nan, 1e-3)
