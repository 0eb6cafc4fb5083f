# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Every nominal kind answers everything the diagnosis asks of it (``nominal.protocol.Nominal``),
so that no module of the diagnosis needs to ask what kind of nominal it holds. ROS-free.

The recording is a Bouc-Wen actuator under a 2 Hz sine with holds (not the stage's own
physics, which the nominals model), the simulation the same actuator with a 10 % larger gain.
"""
import numpy as np
import pytest

from piezo_diagnosis.nominal import MPINominal, Nominal, SimNominal, StageNominal
from piezo_hysteresis.sim.bouc_wen import BoucWenActuator, sine_with_holds

SAMPLE_TIME = 2e-3


@pytest.fixture(scope="module")
def nominals():
    t, x = sine_with_holds(12.0, SAMPLE_TIME, 2.0, 0.0, 5.0, 0.5, lead_in=0.5)
    bw = BoucWenActuator(d=1.2, alpha=5.0, beta=0.9, gamma=0.2, gain=1.0, offset=1.0, noise=0.002, quantum=0.0)
    y = bw.response(x, SAMPLE_TIME, seed=1)
    y_sim = 1.1 * BoucWenActuator(d=1.2, alpha=5.0, beta=0.9, gamma=0.2, gain=1.0, offset=0.0, noise=0.0,
                                  quantum=0.0).response(x, SAMPLE_TIME, seed=0)
    train = slice(0, int(0.65 * x.size))
    return x, y, train, {
        "mpi": MPINominal.fit(x, y, train, SAMPLE_TIME),
        "stage": StageNominal.fit(x, y, train, SAMPLE_TIME),
        "sim": SimNominal.fit(x, y, y_sim, train, SAMPLE_TIME),
    }


@pytest.mark.parametrize("kind", ["mpi", "stage", "sim"])
def test_each_nominal_kind_answers_every_question_of_the_protocol(nominals, kind):
    x, y, train, all_kinds = nominals
    nominal = all_kinds[kind]
    n = x.size
    assert isinstance(nominal, Nominal)                 # every member present
    assert isinstance(nominal.measured, bool) and nominal.measured is False
    assert nominal.own_noise_rms >= 0.0 and np.isfinite(nominal.gain) and np.isfinite(nominal.offset)
    hash(nominal.directions_kind)
    assert nominal.calibration_directions().shape == (n, 2)
    assert nominal.jacobian().shape[0] == n and nominal.jacobian(slice(0, 100)).shape[0] == 100
    assert nominal.delay_difference(1.5, 500).shape == (500,)
    assert nominal.linear_drive_difference(lambda v: v, 500) == pytest.approx(np.zeros(500), abs=1e-9)
    assert nominal.surrogate_difference(nominal.x, 400) == pytest.approx(np.zeros(400), abs=1e-9)
    direction = nominal.gain_direction(300)
    if kind == "sim":
        assert nominal.raw_output.shape == (n,)
        assert nominal.gain == pytest.approx(1 / 1.1, rel=0.05)
        assert direction[0].shape == (300,) and direction[1] == nominal.gain
        again = nominal.calibrated(2.0 * nominal.gain, nominal.offset, y, train)
        assert again.prediction == pytest.approx(2.0 * nominal.gain * nominal.raw_output + nominal.offset)
        assert nominal.directions_kind[0] == "SimNominal"
    else:
        assert nominal.raw_output is None and direction is None and nominal.reidentifiable
        assert (nominal.gain, nominal.offset) == (1.0, 0.0)
        with pytest.raises(TypeError, match="not a simulation to calibrate"):
            nominal.calibrated(1.0, 0.0, y, train)
    # Kinds that differ never share their directions (shared_nominal.SharedDirections).
    assert len({k.directions_kind for k in all_kinds.values()}) == 3
