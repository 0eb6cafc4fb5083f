# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The identification QP solved by ProxQP (proxsuite), warm-started between solves."""
from __future__ import annotations

import enum
import time
from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp

from piezo_hysteresis.identification.polish import matvec, polish


class Status(enum.IntEnum):
    """How an identification step ended; the values are piezo_msgs/Weights' STATUS_* codes."""

    SOLVED = 0        # QP solved to tolerance; weights valid
    MAX_ITER = 1      # iteration limit reached
    INFEASIBLE = 2    # primal or dual infeasible
    REJECTED = 3      # data or solution rejected before or after the solve
    ERROR = 4         # the solver raised
    SKIPPED = 5       # the identifier chose not to solve (too little excitation)
    GATED = 6         # solved, but held back by the validation gate (worse than the weights in effect)

    def __str__(self) -> str:
        return self.name.lower()


SOLVED, MAX_ITER, INFEASIBLE, REJECTED = Status.SOLVED, Status.MAX_ITER, Status.INFEASIBLE, Status.REJECTED
ERROR, SKIPPED, GATED = Status.ERROR, Status.SKIPPED, Status.GATED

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
    status: Status
    iterations: int
    solve_time: float  # [s], wall time around the solver call (polish included)
    message: str = ""
    polished: bool = False         # x is the exact minimiser on the active set (polish.py)
    active_constraints: int = -1   # how many constraints are active at x


class WarmStartedQP:
    """``min 1/2 w^T H w + g^T w  s.t.  C w >= lower`` with a fixed constraint matrix.

    The first call builds a dense ProxQP problem; later calls update H and g and start
    from the previous primal-dual solution (``WARM_START_WITH_PREVIOUS_RESULT``). Each
    solution is then polished exactly on its active set (:mod:`piezo_hysteresis.identification.polish`),
    so equal H and g give bit-identical solutions in any process; if the polish fails, the
    raw solution is returned and the message says why.

    Parameters
    ----------
    C : ndarray, shape (n_in, n)
    lower : ndarray, shape (n_in,)
    eps_abs : float
        Absolute tolerance on primal and dual residuals.
    max_iter : int
    polish : bool
        Polish every solution (the default; off only to measure what the polish changes).
    tie_break : float
        Relative size of the proximal term ``1/2 sum_i d_i (w_i - w_ref,i)^2`` with
        ``d_i = tie_break * H_ii`` (see :meth:`solve`; scaled with each weight's own
        curvature, so a change of the output unit changes nothing): it makes every QP
        strictly convex, so its solution is unique even when H is singular (a window whose
        data leave some weights undetermined) and the polish finds the same one from any
        iterate.
    proximal_steps : int
        Proximal-point steps after the first solve (each re-centres the term on the last
        solution and polishes from there): the pull of the term on a weight the data
        determine shrinks as (d / (lambda + d))^(steps + 1) (lambda the curvature the data
        give it), while weights the data do not determine stay at the reference.
    """

    def __init__(self, C: np.ndarray, lower: np.ndarray, eps_abs: float = 1e-10, max_iter: int = 10_000,
                 polish: bool = True, tie_break: float = 1e-6, proximal_steps: int = 3):
        self.C = np.ascontiguousarray(C, dtype=np.float64)
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.full_like(self.lower, np.inf)
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self.polish = bool(polish)
        self.tie_break = float(tie_break)
        self.proximal_steps = int(proximal_steps)
        self._qp = None

    def reset(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._qp = None

    def _new_problem(self, H, g, C, lower):
        qp = proxqp.dense.QP(H.shape[0], 0, C.shape[0])
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.verbose = False
        qp.init(H, g, None, None, C, lower, self.upper)
        return qp

    def delta(self, H: np.ndarray) -> np.ndarray:
        """The proximal weights ``d_i = tie_break * H_ii`` (a weight whose column is all zero,
        which nothing determines, gets 1e-12 of the mean diagonal); shape (n,).
        """
        diag = np.array(np.diag(H), dtype=np.float64)
        floor = 1e-12 * max(float(diag.mean()), 1e-300)
        return self.tie_break * np.maximum(diag, floor) if self.tie_break else np.zeros_like(diag)

    def objective(self, H: np.ndarray, g: np.ndarray, reference: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The (H, g) of the first solve: with the proximal term ``delta/2 ||w - reference||^2``."""
        H = np.array(H, dtype=np.float64)
        g = np.array(g, dtype=np.float64)
        if self.tie_break:
            delta = self.delta(H)
            H[np.diag_indices(H.shape[0])] += delta
            if reference is not None:
                g -= delta * np.asarray(reference, dtype=np.float64)
        return H, g

    def solve(self, H: np.ndarray, g: np.ndarray, reference: np.ndarray | None = None) -> QPSolution:
        """Solve with Hessian H and linear term g; ``reference`` (default 0) is the point the
        proximal term starts from (the identifier passes the weights in effect).

        Slack tolerances are in each constraint's own terms: relative to a non-zero bound
        (the inverse-superposition slopes, in V per output unit), absolute for a bound at 0
        on a dimensionless weight; so a change of unit (y in um or nm) changes the solution
        only by rounding.
        """
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(g))):
            # Data so extreme that the window matrices overflowed: ProxQP does not return on those.
            return QPSolution(None, ERROR, 0, 0.0, "the QP's matrices are not finite (data too large)")
        size = float(np.max(np.abs(H), initial=0.0))
        if not 1e-100 < size < 1e100:
            # Subnormal or astronomically large entries: ProxQP's iterations slow down to minutes
            # on subnormals. No physical recording comes near either end.
            return QPSolution(None, ERROR, 0, 0.0, f"the QP's matrices are out of range (largest entry {size:.3g})")
        g_size = float(np.max(np.abs(g), initial=0.0))
        if not g_size < 1e100:
            # A linear term this large (one output sample of 1e150, say) kept ProxQP iterating for
            # minutes per solve in the fuzz test (make test once took 24 min in it).
            return QPSolution(None, ERROR, 0, 0.0, f"the QP's linear term is out of range (largest entry "
                                                   f"{g_size:.3g})")
        g_data = np.array(g, dtype=np.float64)
        delta = self.delta(np.asarray(H, dtype=np.float64))
        H, g = self.objective(H, g, reference)
        Hs, gs, Cs, lower = H, g, self.C, self.lower
        tol_scale = np.where(self.lower > 0, self.lower, 1.0)
        start = time.perf_counter()
        try:
            if self._qp is None:
                self._qp = self._new_problem(Hs, gs, Cs, lower)
                self._qp.solve()
                # Only now is there a previous result to start from (asking for one
                # before the first solve crashes proxsuite 0.8).
                self._qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            else:
                self._qp.update(H=Hs, g=gs)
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
            if self.polish:
                # The active-set method alone, from the reference: its KKT check certifies the result.
                start_x = np.zeros(H.shape[0]) if reference is None else np.asarray(reference, dtype=np.float64)
                done = polish(Hs, gs, Cs, lower, start_x, max_steps=4 * self.C.shape[0], tolerance_scale=tol_scale)
                if done.ok:
                    return QPSolution(done.x, SOLVED, int(info.iter), time.perf_counter() - start,
                                      f"{message}; solved by the active-set polish from the reference", True,
                                      int(done.active.size))
            return QPSolution(None, status if status != SOLVED else ERROR, int(info.iter), elapsed, message)
        if not self.polish:
            active = int(np.sum(matvec(Cs, x) - lower <= 1e-7 * np.maximum(1.0, np.abs(lower))))
            return QPSolution(x, SOLVED, int(info.iter), elapsed, "not polished", False, active)
        faces: dict = {}          # factorisations per active set, shared by the proximal steps (same H)
        done = polish(Hs, gs, Cs, lower, x, cache=faces, tolerance_scale=tol_scale)
        if not done.ok:
            return QPSolution(x, SOLVED, int(info.iter), time.perf_counter() - start,
                              f"polish failed ({done.message}): ProxQP's solution, accurate to its tolerance but not "
                              "reproducible to the bit", False, int(done.active.size))
        for _ in range(self.proximal_steps if self.tie_break else 0):
            step = polish(Hs, g_data - delta * done.x, Cs, lower, done.x, cache=faces,
                          tolerance_scale=tol_scale)
            if not step.ok:
                break        # keep the last polished (deterministic) point
            done = step
        return QPSolution(done.x, SOLVED, int(info.iter), time.perf_counter() - start, "", True,
                          int(done.active.size))
