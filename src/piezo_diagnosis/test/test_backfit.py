# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Backfitting: the nominal identified again beside a candidate (``backfit.backfit``), ROS-free.

The recording is a Bouc-Wen actuator (not the MPI family the nominal is identified in)
under a 200 Hz sine with holds, 40 s, untouched and with its output one sample late: the
nominal identified on the late one absorbs part of the lag, so the profile alone fits
less than the sample (and lost the round to a resonance on bench/blind_proxy.py's
recording of this kind); identified again through the delay, it finds it, and nothing else.
(With noise seed 3 instead of 5 two small effects, 1-3 % of the held-out error, come with
the delay: docs/diagnosis.md.)
"""
import numpy as np
import pytest

from piezo_diagnosis import diagnose
from piezo_diagnosis.nominal import MPINominal
from piezo_hysteresis.sim.bouc_wen import BoucWenActuator, sine_with_holds

SAMPLE_TIME = 5e-3


def _recording(late: int) -> dict:
    t, x = sine_with_holds(40.0, SAMPLE_TIME, 1.0, 0.0, 3.6, 0.7, lead_in=2.0)
    bw = BoucWenActuator(d=14.0, alpha=5.0, beta=0.9, gamma=0.2, gain=1.0, offset=-40.0, noise=0.02, quantum=0.005)
    y = bw.response(x, SAMPLE_TIME, seed=5)
    y = np.concatenate([np.full(late, y[0]), y[:y.size - late]])       # ``late`` samples late
    return {"t": t, "x": x, "y": y}


@pytest.fixture(scope="module")
def delayed():
    return _recording(1)


def test_the_untouched_recording_is_told_nothing_is_missing():
    assert diagnose(_recording(0)).effects == []


def _delay(report):
    return [e for e in report.effects if e["name"] == "time_delay"]


def test_a_delay_the_nominal_absorbed_is_found_with_the_nominal_identified_through_it(delayed):
    report = diagnose(delayed)
    (found,) = _delay(report)
    assert found["nominal_identified_again"]
    assert found["params"]["delay_s"] == pytest.approx(SAMPLE_TIME, rel=0.2)
    assert report.nominal["identified_again_through"] == ["time_delay"]
    # Held out, the final model is as close as the noise allows: nothing else is left to name.
    assert [e["name"] for e in report.effects] == ["time_delay"]


def test_an_identification_that_fails_keeps_the_effect_as_a_signature(delayed, monkeypatch):
    def fail(self, *args, **kwargs):
        raise RuntimeError("QP failed: primal infeasible")
    monkeypatch.setattr(MPINominal, "through", fail)
    messages = []
    report = diagnose(delayed, progress=messages.append)
    assert report.nominal["identified_again_through"] == []
    assert all(not e["nominal_identified_again"] for e in report.effects)
    assert any("could not be identified with it (QP failed: primal infeasible)" in m for m in messages)
