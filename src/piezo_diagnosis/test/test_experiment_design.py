# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The experiment that settles a tie: designed inside the recording's drive, and deciding (ROS-free)."""
import dataclasses

import numpy as np
import pytest

from piezo_diagnosis import diagnose
from piezo_diagnosis.experiment_design import design, tied_pairs
from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant

RATE = 1000.0
BASE = dataclasses.replace(DEFAULT_AXES["x"], sensor_noise=3e-3)


def runs(x, seed, **hidden):
    """The stage with ``hidden`` physics and its simulation without, each with its own noise."""
    real = AxisPlant(dataclasses.replace(BASE, **hidden, seed=seed))
    sim = AxisPlant(dataclasses.replace(BASE, seed=seed + 1))
    return real.sensor(real.displacement_um(x)), sim.sensor(sim.displacement_um(x))


def effects_of(report):
    return {e["name"]: [q["name"] for q in e["equivalent"]] for e in report.effects}


def test_tied_pairs_come_from_equivalents_and_possible_effects():
    effects = [{"name": "time_delay", "equivalent": [{"name": "amplifier_bandwidth"}, {"name": "actuator_dynamics"}]}]
    possible = [{"name": "long_creep"}, {"name": "amplifier_bandwidth"}]
    assert tied_pairs(effects, possible) == [("time_delay", "amplifier_bandwidth"), ("time_delay", "actuator_dynamics"),
                                             ("time_delay", "long_creep")]
    assert tied_pairs([], [{"name": "long_creep"}]) == [("long_creep", "")]
    assert tied_pairs([{"name": "output_drift", "equivalent": []}], []) == []


def test_the_designed_drive_stays_inside_what_the_recording_did():
    t = np.arange(20000) / RATE
    x = 1.0 + 4.0 * np.sin(2 * np.pi * 2.0 * t)
    tie = [{"name": "long_creep", "params": {"time_constant_s": 0.4, "gain": 0.01},
            "equivalent": [{"name": "output_drift", "params": {"drift_per_s": 1e-3}}]}]
    d = design(x, 1 / RATE, tie, [])
    assert np.allclose(np.diff(d.t), 1 / RATE)
    assert x.min() <= d.x.min() and d.x.max() <= x.max()
    assert np.max(np.abs(np.diff(d.x))) <= np.max(np.abs(np.diff(x))) * (1 + 1e-9)
    assert d.t[-1] > 3 * 5 * 0.4          # three dwells of five creep time constants
    assert d.tied == [("long_creep", "output_drift")] and "dwell" in d.reasons[0]
    assert design(x, 1 / RATE, [{"name": "time_delay", "params": {}, "equivalent": []}], []) is None


def test_a_tie_under_one_drive_is_decided_by_the_drive_it_designs(tmp_path):
    """A 3 ms delay under a slow sine: as good as a low-pass and a resonance there. The report
    writes next_experiment.csv; the stage recorded under it (and its simulation) decide.
    """
    t = np.arange(int(12 * RATE)) / RATE
    x = 6.0 * np.sin(2 * np.pi * 1.0 * t) * np.clip(t / 3, 0, 1)
    real, sim = runs(x, 1, delay_s=0.003)
    first = diagnose({"t": t, "x": x, "y": real}, {"t": t, "x": x, "y": sim}, out=tmp_path, figures=True)
    print("one sine:", effects_of(first))
    assert len(first.effects) == 1 and first.effects[0]["equivalent"], "no tie: the case no longer tests the design"
    written = np.loadtxt(tmp_path / "next_experiment.csv", delimiter=",", skiprows=1)
    assert (tmp_path / "next_experiment.csv").read_text().startswith("t,x\n")
    assert "The experiment that settles it" in (tmp_path / "report.md").read_text()
    assert np.allclose(written[:, 1], first.next_experiment.x, atol=1e-6)
    t2, x2 = written[:, 0], written[:, 1]
    real2, sim2 = runs(x2, 3, delay_s=0.003)
    second = diagnose({"t": t2, "x": x2, "y": real2}, {"t": t2, "x": x2, "y": sim2}, figures=False)
    print("designed drive:", effects_of(second), second.effects[0]["params"] if second.effects else None)
    assert effects_of(second) == {"time_delay": []}
    assert second.effects[0]["params"]["delay_s"] == pytest.approx(0.003, rel=0.05)
    assert second.next_experiment is None
