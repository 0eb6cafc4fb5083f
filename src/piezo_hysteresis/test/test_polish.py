# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The exact active-set polish after ProxQP, and the validation gate."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from piezo_hysteresis import MPIWeights, RecursiveIdentifier, paper_structure
from piezo_hysteresis.identification.constraints import kuhnen_constraints
from piezo_hysteresis.identification.polish import householder_qr, matvec, min_norm_solve, polish
from piezo_hysteresis.identification.qp import Status, WarmStartedQP
from piezo_hysteresis.identification.regressor import DatabaseMatrices, regressor
from piezo_hysteresis.model.structure import centred_input
from piezo_hysteresis.runtime.trajectory import PickAndPlace
from piezo_hysteresis.sim.stage import Stage

STRUCTURE = paper_structure(3.0, -3.3, 3.3, 1e-3)


def stage_databases(seed: int = 3, n: int = 12, states=(-3.0, -1.0, 0.0, 1.0, 3.0)):
    """x, y of consecutive 1000-sample databases of the simulated stage driven uncompensated."""
    y_d = PickAndPlace(states, seed=seed).generate(n * 1000)
    plant = Stage(seed=seed)["x"]
    x = plant.clip_input(y_d / plant.nominal_gain)
    return x, plant.run(x)[1]


def window_qps(window: int):
    """The (H, g) of every solve of an identifier with this window over the stage databases."""
    x, y = stage_databases()
    state = None
    mats = []
    for i in range(x.shape[0] // 1000):
        part = slice(i * 1000, (i + 1) * 1000)
        phi, state = regressor(STRUCTURE, x[part], y[part], state)
        mats.append(DatabaseMatrices.from_regressor(phi, centred_input(STRUCTURE, x[part])))
        total = DatabaseMatrices.zeros(STRUCTURE.n_parameters)
        for m in mats[-window:]:
            total = total + m
        yield total.A / total.n_samples, total.b / total.n_samples


@pytest.mark.parametrize("window", [1, 7])
def test_polish_keeps_every_constraint_and_does_not_raise_the_cost(window):
    C, lower = kuhnen_constraints(STRUCTURE, 1e-3)
    raw = WarmStartedQP(C, lower, polish=False)
    reference = MPIWeights.nominal(STRUCTURE, 4 / 3).vector
    for H, g in window_qps(window):
        Ht, gt = raw.objective(H, g, reference)
        x = raw.solve(H, g, reference).x
        done = polish(Ht, gt, C, lower, x)
        assert done.ok, done.message
        assert np.min(matvec(C, done.x) - lower) >= -1e-12
        cost = lambda w: 0.5 * w @ Ht @ w + gt @ w   # noqa: E731
        assert cost(done.x) <= cost(x) + 1e-12 * abs(cost(x))


def test_polished_solutions_do_not_depend_on_the_solver_iterate():
    """Two different iterates (cold and warm-started ProxQP) polish to the same bits."""
    C, lower = kuhnen_constraints(STRUCTURE, 1e-3)
    warm = WarmStartedQP(C, lower)
    for H, g in window_qps(1):
        a = warm.solve(H, g).x
        cold = WarmStartedQP(C, lower)
        b = cold.solve(H, g).x
        np.testing.assert_array_equal(a, b)


def test_deterministic_linear_algebra_matches_lapack():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((30, 11))
    q, r = householder_qr(a)
    np.testing.assert_allclose(q @ r, a, atol=1e-13)
    np.testing.assert_allclose(q.T @ q, np.eye(30), atol=1e-13)
    b = rng.standard_normal((20, 7))
    m = b @ b.T                                              # rank 7
    rhs = m @ rng.standard_normal(20)
    np.testing.assert_allclose(min_norm_solve(m, rhs), np.linalg.pinv(m) @ rhs, atol=1e-10)


SCRIPT = textwrap.dedent("""
    import sys, numpy as np
    junk = [np.empty(int(n)) for n in sys.argv[1:]]          # shifts where later arrays land
    sys.path.insert(0, {test_dir!r})
    from test_polish import stage_databases
    from piezo_hysteresis import RecursiveIdentifier, paper_structure
    x, y = stage_databases()
    out = []
    for window in (1, 7):
        ident = RecursiveIdentifier(paper_structure(3.0, -3.3, 3.3, 1e-3), window)
        for i in range(x.shape[0] // 1000):
            r = ident.add_database(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i * 1000)
            out.append(r.weights.vector.tobytes().hex() if r.weights is not None else r.status)
    print(" ".join(out))
""")


def test_two_processes_give_bit_identical_weights():
    """Fresh processes with different heap layouts, including the ill-conditioned N_t = 1 QPs."""
    import pathlib
    script = SCRIPT.format(test_dir=str(pathlib.Path(__file__).parent))
    runs = [subprocess.run([sys.executable, "-c", script, *sizes], capture_output=True, text=True, check=True).stdout
            for sizes in ((), ("7", "1001", "33333"), ("123457",))]
    assert runs[0].split() and runs[0] == runs[1] == runs[2]


def test_the_gate_holds_back_a_worse_candidate_and_lets_a_better_one_through():
    x, y = stage_databases(n=8)
    ident = RecursiveIdentifier(STRUCTURE, 7, validation_gate=True, gate_margin=0.1, gate_history=8)
    results = [ident.add_database(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i * 1000) for i in range(8)]
    assert results[0].gate.verdict == "first" and results[0].ok
    good = ident.weights_
    # A candidate far from the data is held back, and the weights in effect stay.
    bad = MPIWeights(STRUCTURE, good.play, good.superposition * 1.3, good.creep)
    decision = ident._gate(bad)
    assert decision.verdict == "rejected" and decision.candidate_cost > 1.1 * decision.in_effect_cost
    # The weights in effect against themselves, or a better set, pass.
    assert ident._gate(good).verdict == "accepted"
    ident.weights_ = bad
    assert ident._gate(good).verdict == "accepted"


def test_a_gated_result_keeps_the_weights_in_effect():
    """Databases that only dwell after a full-range start: the window's candidate extrapolates."""
    x, y = stage_databases(n=6)
    ident = RecursiveIdentifier(STRUCTURE, 1, validation_gate=True, gate_margin=0.0, gate_history=6)
    for i in range(6):
        ident.add_database(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i * 1000)
    before = ident.weights_
    plant_x = np.full(1000, x[5999])                          # a dwell: one operating point only
    result = ident.add_database(plant_x, np.full(1000, y[5999]) + 0.05, 6000)
    assert result.status == Status.GATED and result.weights is not None
    assert ident.weights_ is before and "validation gate" in result.message
    assert result.gate.candidate_cost > result.gate.in_effect_cost


def test_the_solver_report_says_what_the_window_determines():
    x, y = stage_databases(n=2)
    ident = RecursiveIdentifier(STRUCTURE, 1)
    r = ident.add_database(x[:1000], y[:1000], 0)
    assert r.polished and r.active_constraints >= 0
    assert 0 < r.window.rank <= STRUCTURE.n_parameters
    assert r.window.input_min == pytest.approx(x[:1000].min()) and r.window.input_max == pytest.approx(x[:1000].max())
    flat = ident.add_database(np.full(1000, 0.5), y[1000:2000], 1000)
    assert flat.window.rank < r.window.rank and flat.window.condition == float("inf")


@pytest.mark.parametrize("scale, message", [(np.inf, "not finite"), (1e-320, "out of range"), (1e120, "out of range")])
def test_a_qp_with_matrices_no_recording_gives_is_refused_at_once(scale, message):
    C, lower = kuhnen_constraints(STRUCTURE, 1e-3)
    n = STRUCTURE.n_parameters
    solution = WarmStartedQP(C, lower).solve(np.eye(n) * scale, np.ones(n))
    assert solution.x is None and solution.status == Status.ERROR and message in solution.message


def test_a_qp_whose_linear_term_no_recording_gives_is_refused_at_once():
    C, lower = kuhnen_constraints(STRUCTURE, 1e-3)
    n = STRUCTURE.n_parameters
    solution = WarmStartedQP(C, lower).solve(np.eye(n), np.full(n, 1e150))
    assert solution.x is None and solution.status == Status.ERROR and "linear term is out of range" in solution.message
