# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`experiment recording` on the kinds of recording real actuators give: unipolar drives,
outputs with offsets in um or V, 200 Hz to 10 kHz, lead-ins, holds; from the project's
unipolar stage and from a Bouc-Wen actuator that is not the project's model.
"""
import dataclasses
import json

import numpy as np
import pytest

from piezo_experiments.experiment import main
from piezo_hysteresis.sim.bouc_wen import BoucWenActuator, decaying_sine, sine_with_holds
from piezo_hysteresis.sim.stage import UNIPOLAR_AXES, AxisPlant


def write_csv(path, t, x, y):
    np.savetxt(path, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="", fmt="%.12g")
    return path


def run(path, tmp_path, *extra):
    out = tmp_path / (path.stem + "_out")
    assert main(["recording", "--csv", str(path), "--out", str(out), *extra]) == 0
    return json.loads((out / "results.json").read_text())


def unipolar_stage(sample_rate, duration, frequency, offset_um=120.0):
    """The simulated XYZ200M behind a -1 ... 7.5 V amplifier, sensor in um with an offset."""
    p = dataclasses.replace(UNIPOLAR_AXES["x"], sample_time_s=1.0 / sample_rate, sensor_offset=offset_um,
                            adc_min=offset_um - 100.0, adc_max=offset_um + 100.0)
    t, x = decaying_sine(duration, 1.0 / sample_rate, frequency, 3.25, 3.5, 1e9, lead_in=0.5)
    return t, x, AxisPlant(p).run(x)[1]


@pytest.mark.parametrize("rate, duration, frequency", [(200, 30.0, 1.0), (1000, 12.0, 2.0), (10_000, 2.5, 4.0)])
def test_unipolar_stage_recordings_mpi_beats_plain_play(tmp_path, rate, duration, frequency):
    path = write_csv(tmp_path / f"stage_{rate}.csv", *unipolar_stage(rate, duration, frequency))
    r = run(path, tmp_path, "--unit", "um")
    h = r["nrmse_holdout"]
    print(rate, "Hz: MPI", h["mpi"], "plain play", h["plain_play"], r["model"]["fit"])
    assert r["train"]["t_start"] == pytest.approx(0.5, abs=2.0 / rate)        # the lead-in is found
    assert h["mpi"] < h["plain_play"]


def test_offset_and_unit_do_not_change_the_fit(tmp_path):
    """The same synthetic recording read with another sensor offset and in nm instead of um."""
    t, x, y = unipolar_stage(1000, 8.0, 2.0)
    a = run(write_csv(tmp_path / "um.csv", t, x, y), tmp_path, "--unit", "um")
    b = run(write_csv(tmp_path / "nm.csv", t, x, 1000.0 * (y - 120.0) - 5e4), tmp_path, "--unit", "nm")
    assert a["model"]["creep_eigenvalues"] == b["model"]["creep_eigenvalues"]
    assert b["nrmse_holdout"]["mpi"] == pytest.approx(a["nrmse_holdout"]["mpi"], abs=1e-6)


@pytest.mark.parametrize("name", ["decaying_10khz", "sine_200hz_um", "holds_200hz_um"])
def test_recordings_of_an_actuator_that_is_not_ours(tmp_path, name):
    """Bouc-Wen hysteresis with two-time-constant creep: a 10 kHz decaying sine about 3 V read
    in V, and 200 Hz drives (a sine, a sine with holds) over 0 ... 3.6 V read in um about -100.
    """
    if name == "decaying_10khz":
        t, x = decaying_sine(3.0, 1e-4, 10.0, 3.0, 3.0, 4.0, lead_in=0.2)
        actuator = BoucWenActuator(d=1.0, alpha=0.35, beta=0.25, gamma=0.05, gain=0.9, offset=0.45, noise=1e-3)
    else:
        actuator = BoucWenActuator(d=14.0, alpha=5.0, beta=0.9, gamma=0.2, offset=-123.0, noise=0.02, quantum=0.005)
        t, x = (decaying_sine(30.0, 5e-3, 1.0, 1.8, 1.8, 1e9, lead_in=2.0) if name == "sine_200hz_um"
                else sine_with_holds(30.0, 5e-3, 1.0, 0.0, 3.6, 0.7, lead_in=2.0))
    y = actuator.response(x, t[1] - t[0])
    r = run(write_csv(tmp_path / f"{name}.csv", t, x, y), tmp_path)
    h = r["nrmse_holdout"]
    print(name, "MPI", h["mpi"], "QP", h["mpi_qp"], "plain play", h["plain_play"], r["model"]["fit"])
    assert h["mpi"] < h["plain_play"]
