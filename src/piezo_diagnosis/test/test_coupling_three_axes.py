# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Cross-coupling in a three-axis recording: x carries a fraction of z's displacement,
concealed at twice the sensor noise; y is recorded too (a decoy). The diagnosis must pick
z, name cross_coupling and fit its gain within 20 %.
"""
import dataclasses

import numpy as np
import pytest

from piezo_diagnosis.studies.blind import SAMPLE_TIME, drive
from piezo_diagnosis import diagnose
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant, noise_free_output

NOISE = 3e-3                 # sensor noise rms [V]
RATIO = 2.0                  # the coupling's rms contribution over the noise


def write(path, t, columns):
    header = "t,x,y,x_y,y_y,x_z,y_z"
    np.savetxt(path, np.column_stack([t, *columns]), delimiter=",", header=header, comments="", fmt="%.9g")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("coupling")
    rng = np.random.default_rng(11)
    n = 30_000
    x, x_y, x_z = drive(rng, n, balanced=True), drive(rng, n), drive(rng, n)
    axes = {a: dataclasses.replace(DEFAULT_AXES[a], sensor_noise=NOISE, seed=int(rng.integers(2**31))) for a in "xyz"}
    um = {a: AxisPlant(axes[a]).displacement_um(drive_) for a, drive_ in (("y", x_y), ("z", x_z))}
    y_other = {a: AxisPlant(dataclasses.replace(axes[a], seed=int(rng.integers(2**31)))).sensor(um[a])
               for a in ("y", "z")}
    unit = noise_free_output(dataclasses.replace(axes["x"], coupling_gain=1.0, coupling_axis="z"), x,
                             coupled_um=um["z"]) - noise_free_output(axes["x"], x)
    gain = RATIO * NOISE / float(np.sqrt(np.mean(unit ** 2)))
    real = AxisPlant(dataclasses.replace(axes["x"], coupling_gain=gain, coupling_axis="z"))
    y_real = real.sensor(real.displacement_um(x, um["z"]))
    sim = AxisPlant(dataclasses.replace(axes["x"], seed=int(rng.integers(2**31))))
    y_sim = sim.sensor(sim.displacement_um(x))
    t = np.arange(n) * SAMPLE_TIME
    others = [x_y, y_other["y"], x_z, y_other["z"]]
    write(out / "real.csv", t, [x, y_real, *others])
    write(out / "sim.csv", t, [x, y_sim, *others])
    found = diagnose(out / "real.csv", out / "sim.csv", axis="x", out=out / "report", figures=False, jobs=2).to_dict()
    # Both sensors give 0.1 V/um: the gain in sensor volts per sensor volt is the one in um/um.
    return found, gain * DEFAULT_AXES["x"].sensor_gain_per_um / DEFAULT_AXES["z"].sensor_gain_per_um


def test_the_coupling_is_named_on_the_right_axis_with_its_gain(report):
    found, truth = report
    assert [e["name"] for e in found["effects"]] == ["cross_coupling"], found["verdict"]
    params = found["effects"][0]["params"]
    print(f"cross_coupling from {params['axis']}: gain {params['gain']:.5f} (concealed {truth:.5f})")
    assert params["axis"] == "z"
    assert abs(params["gain"] - truth) <= 0.2 * abs(truth)
