# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Effects are classes in one registry: an effect that exists only in this test is one class
and one registration, and the diagnosis tries it, names it and reports it.
"""
import math

import numpy as np
import pytest

from piezo_diagnosis.api import diagnose
from piezo_diagnosis.candidates import by_name, pool
from piezo_hysteresis import physics
from piezo_hysteresis.runtime.trajectory import PickAndPlace
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisParameters, input_chain, noise_free_output

HUM_HZ = 50.0


class MainsHum(physics.Effect):
    """Pick-up of the mains on the sensor cable: ``a cos(2 pi 50 t) + b sin(2 pi 50 t)``."""

    name = "mains_hum"
    keys = ("cos_amplitude", "sin_amplitude")
    key = "cos_amplitude"
    acts_on = "output"
    separating_drives = {"output_drift": "a hold: the hum goes on at 50 Hz, a drift does not oscillate"}

    def params(self, c):
        return [physics.Param(k, -c.y_span, c.y_span) for k in self.keys]

    def starts(self, c):
        return [{"cos_amplitude": 0.0, "sin_amplitude": 0.0}]

    def on_output(self, values, c, y):
        t = np.arange(y.shape[0]) * c.sample_time
        return values["cos_amplitude"] * np.cos(2 * math.pi * HUM_HZ * t) + \
            values["sin_amplitude"] * np.sin(2 * math.pi * HUM_HZ * t)


@pytest.fixture
def hum():
    with physics.registered_while(MainsHum()) as effect:
        yield effect
    assert "mains_hum" not in {e.name for e in physics.registered()}


def test_the_nine_effects_are_registered_once_with_their_stage_fields():
    names = [e.name for e in physics.registered()]
    assert len(names) == len(set(names)) == 9
    fields = [f for e in physics.registered() for f in e.stage_fields.values()]
    assert len(fields) == len(set(fields))
    assert all(hasattr(AxisParameters(), f) for f in fields)
    # the stage runs the drive-side processors in signal order: delay, slew limit, low-pass
    chain = input_chain(AxisParameters(delay_s=1e-3, slew_v_per_s=500.0, amplifier_cutoff_hz=100.0))
    assert [type(p).__name__ for p in chain] == ["TimeDelay", "SlewRateLimit", "FirstOrderLowPass"]


def test_a_registry_refuses_a_taken_name_and_keys_it_does_not_have():
    class Twin(MainsHum):
        name = "time_delay"

    with pytest.raises(ValueError, match="registered already"):
        physics.register(Twin())

    class Misnamed(MainsHum):
        name = "misnamed"
        key = "amplitude"

    with pytest.raises(ValueError, match="not among its parameters"):
        physics.register(Misnamed())
    with pytest.raises(KeyError, match="known: time_delay"):
        physics.get("backlash")


def test_an_effect_that_exists_only_in_this_test_is_tried_and_named(tmp_path, hum):
    assert by_name("mains_hum").key == MainsHum.key and pool()[-1] is by_name("mains_hum")
    assert physics.separating_drive("output_drift", "mains_hum").startswith("a hold")
    ts, n = 1e-3, 12_000
    x = PickAndPlace(final_states=(-5.0, 2.0, -1.0, 6.0, 0.5), move_time=(0.05, 0.6), dwell_time=(0.2, 1.0),
                     seed=4).generate(n)
    stage = DEFAULT_AXES["x"]
    y_sim = noise_free_output(stage, x)
    t = np.arange(n) * ts
    # the hum written here, not by the class: 1.5 mV at 0.7 rad, under 0.5 mV of noise
    y_real = y_sim + 1.5e-3 * np.cos(2 * math.pi * HUM_HZ * t - 0.7) + \
        5e-4 * np.random.default_rng(0).standard_normal(n)
    real, sim = ({"t": t, "x": x, "y": y} for y in (y_real, y_sim))
    report = diagnose(real, sim, out=tmp_path, figures=False).to_dict()
    assert [e["name"] for e in report["effects"]] == ["mains_hum"], report["effects"]
    found = report["effects"][0]["params"]
    assert found["cos_amplitude"] == pytest.approx(1.5e-3 * math.cos(0.7), rel=0.05)
    assert found["sin_amplitude"] == pytest.approx(1.5e-3 * math.sin(0.7), rel=0.05)
    assert "mains_hum" in {c["name"] for c in report["candidates"]}
    # the simulated stage has no field for it: sim_params.yaml says nothing of it
    assert "amplitude" not in (tmp_path / "sim_params.yaml").read_text()
