"""The identification QP solved by ProxQP (proxsuite), warm-started between solves."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp

SOLVED, MAX_ITER, INFEASIBLE, REJECTED, ERROR = "solved", "max_iter", "infeasible", "rejected", "error"
SKIPPED = "skipped"   # the identifier chose not to solve (too little excitation)

_STATUS = {
    proxqp.QPSolverOutput.PROXQP_SOLVED: SOLVED,
    proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED: MAX_ITER,
    proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE: INFEASIBLE,
    proxqp.QPSolverOutput.PROXQP_DUAL_INFEASIBLE: INFEASIBLE,
    proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: INFEASIBLE,
}


@dataclass(frozen=True)
class QPSolution:
    x: np.ndarray | None
    status: str
    iterations: int
    solve_time: float  # [s], wall time around the solver call
    message: str = ""


class WarmStartedQP:
    """``min 1/2 w^T H w + g^T w  s.t.  C w >= lower`` with a fixed constraint matrix.

    The first call builds a dense ProxQP problem; later calls update H and g and start
    from the previous primal-dual solution (``WARM_START_WITH_PREVIOUS_RESULT``).

    Parameters
    ----------
    C : ndarray, shape (n_in, n)
    lower : ndarray, shape (n_in,)
    eps_abs : float
        Absolute tolerance on primal and dual residuals.
    max_iter : int
    """

    def __init__(self, C: np.ndarray, lower: np.ndarray, eps_abs: float = 1e-10, max_iter: int = 10_000):
        self.C = np.ascontiguousarray(C, dtype=np.float64)
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.full_like(self.lower, np.inf)
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self._qp = None

    def reset(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._qp = None

    def _new_problem(self, H, g):
        qp = proxqp.dense.QP(H.shape[0], 0, self.C.shape[0])
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.verbose = False
        qp.init(H, g, None, None, self.C, self.lower, self.upper)
        return qp

    def solve(self, H: np.ndarray, g: np.ndarray) -> QPSolution:
        H = np.ascontiguousarray(H, dtype=np.float64)
        g = np.asarray(g, dtype=np.float64)
        start = time.perf_counter()
        try:
            if self._qp is None:
                self._qp = self._new_problem(H, g)
                self._qp.solve()
                # Only now is there a previous result to start from (asking for one
                # before the first solve crashes proxsuite 0.8).
                self._qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            else:
                self._qp.update(H=H, g=g)
                self._qp.solve()
        except Exception as exc:  # proxsuite raises plain ValueError/RuntimeError on bad input
            self._qp = None
            return QPSolution(None, ERROR, 0, time.perf_counter() - start, f"ProxQP raised: {exc}")
        elapsed = time.perf_counter() - start
        info = self._qp.results.info
        status = _STATUS.get(info.status, ERROR)
        x = np.array(self._qp.results.x)
        if status != SOLVED or not np.all(np.isfinite(x)):
            message = f"ProxQP status {info.status.name} after {info.iter} iterations"
            self._qp = None  # a failed solve is no starting point
            return QPSolution(None, status if status != SOLVED else ERROR, int(info.iter), elapsed, message)
        return QPSolution(x, SOLVED, int(info.iter), elapsed)
