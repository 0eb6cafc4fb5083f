# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np

from piezo_experiments.closed_loop import run_closed_loop
from piezo_hysteresis import RecursiveIdentifier, paper_structure
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.runtime.trajectory import PickAndPlace
from piezo_hysteresis.sim.stage import Stage

STRUCTURE = paper_structure(max_abs_input=3.0, y_min=-3.3, y_max=3.3, sample_time=1e-3)


def run(y_d, identify, n_k=1000, n_t=7, seed=0):
    plant = Stage(seed=seed)["x"]
    comp = FeedforwardCompensator(STRUCTURE, plant.nominal_gain, (-7.5, 7.5), n_k)
    return run_closed_loop(y_d, plant, comp, RecursiveIdentifier(STRUCTURE, n_t) if identify else None)


def test_online_identification_beats_no_compensation_by_a_wide_margin():
    y_d = PickAndPlace((-3, -1, 0, 1, 3), seed=4).generate(20_000)
    comp, unc = run(y_d, True), run(y_d, False)
    assert all(r.ok for r in comp.results)
    assert comp.nrmse(3) < unc.nrmse(3) / 5
    # before the first database there is no compensation: both runs agree exactly there
    np.testing.assert_array_equal(comp.x[:1000], unc.x[:1000])


def test_runs_are_deterministic():
    y_d = PickAndPlace((-3, 0, 3), seed=1).generate(5000)
    a, b = run(y_d, True), run(y_d, True)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.nrmse() == b.nrmse()
