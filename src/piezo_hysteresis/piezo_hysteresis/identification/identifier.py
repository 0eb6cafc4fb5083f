# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Recursive identification over a window of databases (paper Sec. 4, Eq. 7-9)."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from piezo_hysteresis._checks import ModelError, finite_vector
from piezo_hysteresis.identification.constraints import kuhnen_constraints
from piezo_hysteresis.identification.qp import GATED, REJECTED, SKIPPED, SOLVED, Status, WarmStartedQP
from piezo_hysteresis.identification.regressor import DatabaseMatrices, database_matrices, regressor
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure
from piezo_hysteresis.model.weights import DEFAULT_SLOPE_EPS, MPIWeights

#: A sample further than this many half-spans of the model's input or output range from its
#: centre is refused (add_database): no stage is driven or reads that far outside its operating range.
OUTPUT_RANGE_FACTOR = 10.0


@dataclass(frozen=True)
class WindowReport:
    """How well the window's data determine the weights (for the Weights solver report)."""

    rank: int = 0                        # numerical rank of the window's A (of n_parameters)
    condition: float = float("nan")      # largest over smallest eigenvalue of A (inf if singular)
    input_min: float = float("nan")      # drive range over the window's databases [V]
    input_max: float = float("nan")

    @classmethod
    def of(cls, total: DatabaseMatrices) -> "WindowReport":
        try:
            eig = np.linalg.eigvalsh(0.5 * (total.A + total.A.T))
        except (np.linalg.LinAlgError, ValueError):      # data so extreme that A is not finite
            return cls(0, float("nan"), float(total.x_min), float(total.x_max))
        top = float(eig[-1]) if eig.size else 0.0
        rank = int(np.sum(eig > 1e-10 * top)) if top > 0 else 0
        condition = top / float(eig[0]) if eig.size and eig[0] > 1e-10 * top and top > 0 else float("inf")
        return cls(rank, condition, float(total.x_min), float(total.x_max))


@dataclass(frozen=True)
class GateDecision:
    """The validation gate's verdict on a candidate weight set (``verdict`` "off" when disabled)."""

    verdict: str = "off"                 # off | first | accepted | rejected
    candidate_cost: float = float("nan")  # mean squared equation error on the validation databases [V^2]
    in_effect_cost: float = float("nan")  # the same for the weights in effect [V^2]
    databases: int = 0                   # how many databases it validated on


@dataclass(frozen=True)
class IdentificationResult:
    """Outcome of one database: new weights, or why there are none.

    ``weights`` are set for status solved (they take effect) and for status gated (the
    candidate the validation gate held back, for inspection).
    """

    database_index: int
    window_size: int
    status: Status
    weights: MPIWeights | None
    cost: float          # 1/2 sum E^2 over the window, per sample [V^2]
    solve_time: float    # [s]
    iterations: int
    message: str = ""
    polished: bool = False
    active_constraints: int = -1
    window: WindowReport = WindowReport()
    gate: GateDecision = GateDecision()

    @property
    def ok(self) -> bool:
        return self.status == SOLVED and self.weights is not None


def _check_options(window_size=1, ridge=0.0, forgetting_factor=1.0, weight_change_penalty=0.0,
                   min_excitation=0.0, gate_margin=0.0, gate_history=1, validation_gate=False) -> None:
    """Raise :class:`ModelError` naming the first invalid identifier option."""
    if int(window_size) < 1:
        raise ModelError(f"window size N_t must be >= 1, got {window_size}")
    if not (np.isfinite(ridge) and ridge >= 0):
        raise ModelError(f"ridge must be >= 0, got {ridge!r}")
    if not (np.isfinite(forgetting_factor) and 0 < forgetting_factor <= 1):
        raise ModelError(f"forgetting_factor must be in (0, 1], got {forgetting_factor!r}")
    if not (np.isfinite(weight_change_penalty) and weight_change_penalty >= 0):
        raise ModelError(f"weight_change_penalty must be >= 0, got {weight_change_penalty!r}")
    if not (np.isfinite(min_excitation) and 0 <= min_excitation <= 1):
        raise ModelError(f"min_excitation must be in [0, 1], got {min_excitation!r}")
    if not (np.isfinite(gate_margin) and gate_margin >= 0):
        raise ModelError(f"gate_margin must be >= 0, got {gate_margin!r}")
    if int(gate_history) < 1:
        raise ModelError(f"gate_history must be >= 1, got {gate_history!r}")


class RecursiveIdentifier:
    """Turns each database into ``A_i, b_i, c_i``, sums the ``N_t`` newest and solves the QP.

    ``min_w 1/2 w^T A w + b^T w`` s.t. Kuhnen's constraints, with ``A = sum A_i`` and
    ``b = sum b_i`` over the window (Eq. 9, ERRATA item 5). Databases must arrive in
    order; the operator state is carried from one to the next so the regressor of a
    database starts where the previous one ended.

    Parameters
    ----------
    structure : ModelStructure
    window_size : int
        N_t >= 1; 1 is the classic one-database identification.
    slope_eps : float
        Lower bound on the inverse-superposition partial sums, relative to the structure's
        nominal slope (:attr:`ModelStructure.nominal_slope`).
    ridge : float
        Tikhonov term ``ridge * trace(A)/n * I`` added to the averaged A (0 = the paper's QP).
    forgetting_factor : float
        lambda in (0, 1]: database j places back in the window enters with weight lambda^j
        (1 = the paper's hard window). With a large ``window_size`` this is exponential
        forgetting instead of a window.
    weight_change_penalty : float
        mu >= 0: adds ``mu * trace(A)/n * ||w - w_prev||^2 / 2`` to the cost, a soft limit
        on how fast the weights move from one solve to the next (0 = the paper's QP).
    min_excitation : float
        A database whose drive spans less than ``min_excitation`` times the play-threshold
        range (2 max r_H) is skipped: it is not added to the window and no new weights
        are computed from it (0 = never skip). Status ``skipped``.
    validation_gate : bool
        Before new weights take effect, compare their mean squared equation error (Eq. 9's
        cost) over the ``gate_history`` newest databases with that of the weights in effect;
        a candidate worse by more than ``gate_margin`` (relative) is held back (status
        ``gated``) and the weights in effect stay. The newest databases include ones older
        than the window, so a candidate fitted to a window that no longer covers the whole
        operating range -- which extrapolates where the stage will go again -- is caught.
        Off = the paper's identification.
    gate_margin : float
        Relative worsening the gate tolerates (0.1: 10 %).
    gate_history : int
        Databases the gate validates on (the newest ones, the window's included).
    eps_abs, max_iter
        ProxQP settings.

    Attributes
    ----------
    weights_ : MPIWeights or None
        Newest valid weights.
    n_databases_ : int
        Databases consumed so far.
    """

    def __init__(self, structure: ModelStructure, window_size: int = 7, *, slope_eps: float = DEFAULT_SLOPE_EPS,
                 ridge: float = 0.0, forgetting_factor: float = 1.0, weight_change_penalty: float = 0.0,
                 min_excitation: float = 0.0, validation_gate: bool = False, gate_margin: float = 0.1,
                 gate_history: int = 20, eps_abs: float = 1e-10, max_iter: int = 10_000):
        _check_options(window_size=window_size, ridge=ridge, forgetting_factor=forgetting_factor,
                       weight_change_penalty=weight_change_penalty, min_excitation=min_excitation,
                       gate_margin=gate_margin, gate_history=gate_history)
        if not (np.isfinite(slope_eps) and slope_eps > 0):
            raise ModelError(f"slope_eps must be > 0, got {slope_eps!r}")
        self.validation_gate = bool(validation_gate)
        self.gate_margin = float(gate_margin)
        self.gate_history = int(gate_history)
        self._history: deque[DatabaseMatrices] = deque(maxlen=self.gate_history)
        self.forgetting_factor = float(forgetting_factor)
        self.weight_change_penalty = float(weight_change_penalty)
        self.min_excitation = float(min_excitation)
        self.structure = structure
        self.window_size = int(window_size)
        self.slope_eps = float(slope_eps)
        self.ridge = float(ridge)
        C, lower = kuhnen_constraints(structure, self.slope_eps)
        self._qp = WarmStartedQP(C, lower, eps_abs=eps_abs, max_iter=max_iter)
        self._window: deque[DatabaseMatrices] = deque(maxlen=self.window_size)
        self._state = OperatorState.relaxed(structure)
        self._next_sample: int | None = None
        self.weights_: MPIWeights | None = None
        self.n_databases_ = 0

    #: Options :meth:`retune` changes between databases.
    RETUNABLE = ("window_size", "ridge", "forgetting_factor", "weight_change_penalty", "min_excitation",
                 "validation_gate", "gate_margin", "gate_history")

    #: The options :meth:`from_params` takes, named as the identifier node's parameters.
    OPTIONS = ("window_size", "slope_eps", "ridge", "forgetting_factor", "weight_change_penalty", "min_excitation",
               "validation_gate", "gate_margin", "gate_history", "eps_abs", "max_iter")

    @classmethod
    def from_params(cls, structure: ModelStructure, params: dict) -> "RecursiveIdentifier":
        """An identifier from parameter values named as the node's (:attr:`OPTIONS`; others are
        ignored, missing ones take the defaults): the node and the offline runs build it alike.
        """
        options = {name: params[name] for name in cls.OPTIONS if name in params}
        window_size = options.pop("window_size", 7)
        return cls(structure, window_size, **options)

    def retune(self, **options) -> None:
        """Change options between two databases (all or none; :class:`ModelError` if one is invalid).

        A smaller ``window_size`` (N_t) or ``gate_history`` keeps the newest databases; a
        larger one fills up with the databases to come.
        """
        unknown = sorted(set(options) - set(self.RETUNABLE))
        if unknown:
            raise ModelError(f"not retunable: {', '.join(unknown)} (retunable: {', '.join(self.RETUNABLE)})")
        _check_options(**options)
        for name, value in options.items():
            if name == "window_size":
                self.window_size = int(value)
                self._window = deque(self._window, maxlen=self.window_size)
            elif name == "gate_history":
                self.gate_history = int(value)
                self._history = deque(self._history, maxlen=self.gate_history)
            elif name == "validation_gate":
                self.validation_gate = bool(value)
            else:
                setattr(self, name, float(value))

    @property
    def min_samples(self) -> int:
        """Fewest samples a database may have (one per unknown)."""
        return self.structure.n_parameters

    def window_matrices(self) -> DatabaseMatrices:
        """Sum over the window, newest weighted 1, older ones by powers of the forgetting factor."""
        total = DatabaseMatrices.zeros(self.structure.n_parameters)
        for age, m in enumerate(reversed(self._window)):
            total = total + (m if self.forgetting_factor == 1.0 else m.scaled(self.forgetting_factor ** age))
        return total

    def warm_up(self, x: np.ndarray) -> None:
        """Advance the operator state through inputs that form no database (e.g. an idle lead-in)."""
        x = finite_vector(x, "warm-up x")
        _, self._state = regressor(self.structure, x, np.zeros_like(x), self._state)
        self._next_sample = None

    def add_database(self, x: np.ndarray, y: np.ndarray, first_sample_index: int | None = None,
                     initial_state: OperatorState | None = None) -> IdentificationResult:
        """Consume one database and solve the QP over the window.

        Parameters
        ----------
        x, y : ndarray, shape (N_k,)
            Drive voltage and measured output.
        first_sample_index : int, optional
            Sample index of x[0]; a gap to the previous database re-initialises the
            operator state and says so in the result's message.
        initial_state : OperatorState, optional
            The operator state before x[0] as the compensator tracked it. Used where the
            carried state does not reach (the first database, or after a gap); without it
            those start relaxed at x[0], which is wrong for every play operator whose
            threshold the drive does not cross within the database.

        Raises
        ------
        ModelError
            For non-finite or mismatched data, or too few samples. Nothing is changed then.
        """
        x = finite_vector(x, "database x", min_length=self.min_samples)
        y = finite_vector(y, "database y", length=x.shape[0])
        self._check_plausible(x, y)
        notes = []
        if initial_state is not None:
            initial_state = initial_state.copy().check(self.structure)
        state = self._state
        if first_sample_index is not None and self._next_sample is not None and first_sample_index != self._next_sample:
            source = "the database's" if initial_state is not None else "relaxed at x[0]"
            notes.append(f"gap: expected sample {self._next_sample}, got {first_sample_index}; state from {source}")
            state = initial_state if initial_state is not None else OperatorState.relaxed(self.structure, float(x[0]))
        elif self._next_sample is None and self.n_databases_ == 0 and initial_state is not None:
            state = initial_state      # the first database this identifier sees (maybe mid-run)
        matrices, _, new_state = database_matrices(self.structure, x, y, state)
        if not matrices.finite:
            raise ModelError("the database's matrices are not finite (data too large); database not used")
        # Commit data before solving: a failed solve must not lose the database.
        self._state = new_state
        self._next_sample = None if first_sample_index is None else first_sample_index + x.shape[0]
        index = self.n_databases_
        self.n_databases_ += 1
        span = float(np.ptp(x))
        needed = self.min_excitation * 2 * float(self.structure.play_thresholds[-1])
        if span < needed:
            return IdentificationResult(index, len(self._window), SKIPPED, None, float("nan"), 0.0, 0,
                                        "; ".join([*notes, f"drive spans {span:.3g} V < {needed:.3g} V: "
                                                   "too little excitation, database not used"]))
        self._window.append(matrices)
        self._history.append(matrices)
        return self._solve(index, notes)

    def _check_plausible(self, x: np.ndarray, y: np.ndarray) -> None:
        """Refuse samples this stage cannot give: further from the centre of the model's input or
        output range than OUTPUT_RANGE_FACTOR half-spans (a converter glitch, a sensor fault, a
        corrupted message). Such a database, kept in the window, poisons the next N_t solves (one
        reading of 1e10 V made the next ProxQP solve take 44 s and every gate decision NaN).
        """
        s = self.structure
        for name, v, (lo, hi), unit in (("x", x, s.input_range, "V"), ("y", y, s.output_range, s.output_unit)):
            centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            far = np.flatnonzero(np.abs(v - centre) > OUTPUT_RANGE_FACTOR * half)
            if far.size:
                k = int(far[0])
                raise ModelError(f"database {name}[{k}] = {v[k]:.6g} {unit} lies beyond {OUTPUT_RANGE_FACTOR:g} "
                                 f"half-spans of the model's {'input' if name == 'x' else 'output'} range "
                                 f"[{lo:g}, {hi:g}] from its centre: not a sample of this stage; database not used")

    def add_matrices(self, matrices: DatabaseMatrices) -> IdentificationResult:
        """Consume a database given as its matrices ``A_i, b_i, c_i`` and solve the QP over the window.

        For data too long for one regressor (a recording of 10^6 samples: sum the matrices
        of consecutive pieces, carrying the operator state, and add the sum once). The
        operator state is not advanced, and no excitation check is made.
        """
        if matrices.A.shape != (self.structure.n_parameters,) * 2 or matrices.n_samples < self.min_samples:
            raise ModelError(f"database matrices of shape {matrices.A.shape} over {matrices.n_samples} samples do "
                             f"not fit {self.structure.n_parameters} unknowns")
        if not matrices.finite:
            raise ModelError("database matrices are not finite")
        index = self.n_databases_
        self.n_databases_ += 1
        self._next_sample = None
        self._window.append(matrices)
        self._history.append(matrices)
        return self._solve(index, [])

    def _solve(self, index: int, notes: list[str]) -> IdentificationResult:
        total = self.window_matrices()
        scale = 1.0 / total.n_samples
        H = total.A * scale
        g = total.b * scale
        level = np.trace(H) / H.shape[0]
        if self.ridge:
            H = H + self.ridge * level * np.eye(H.shape[0])
        if self.weight_change_penalty and self.weights_ is not None:
            mu = self.weight_change_penalty * level
            H = H + mu * np.eye(H.shape[0])
            g = g - mu * self.weights_.vector
        # Among the minimisers of a singular window QP, the one nearest the weights in effect
        # (the nominal model before the first solve): the choice ProxQP's warm start made
        # approximately, now made exactly and so reproducibly.
        reference = (self.weights_ or MPIWeights.nominal(self.structure, 1.0 / max(self.structure.nominal_slope,
                                                                                    1e-300))).vector
        solution = self._qp.solve(H, g, reference)
        window = len(self._window)
        report = WindowReport.of(total)
        if solution.message:
            notes = [*notes, solution.message]
        common = dict(polished=solution.polished, active_constraints=solution.active_constraints, window=report)
        if solution.x is None:
            return IdentificationResult(index, window, solution.status, None, float("nan"), solution.solve_time,
                                        solution.iterations, "; ".join(notes), **common)
        w = self._project_sign_bounds(solution.x)
        weights = MPIWeights.from_vector(self.structure, w)
        problems = weights.violations(self.slope_eps)   # the compensator checks the same, to the same tolerance
        cost = total.cost(w) * scale
        if problems:
            return IdentificationResult(index, window, REJECTED, None, cost, solution.solve_time, solution.iterations,
                                        "; ".join([*notes, "solution violates constraints: " + "; ".join(problems)]),
                                        **common)
        gate = self._gate(weights)
        if gate.verdict == "rejected":
            notes.append(f"held back by the validation gate: equation error {gate.candidate_cost:.4g} V^2 over the "
                         f"{gate.databases} newest databases against {gate.in_effect_cost:.4g} V^2 for the weights "
                         f"in effect (margin {100 * self.gate_margin:g} %)")
            return IdentificationResult(index, window, GATED, weights, cost, solution.solve_time,
                                        solution.iterations, "; ".join(notes), gate=gate, **common)
        self.weights_ = weights
        return IdentificationResult(index, window, SOLVED, weights, cost, solution.solve_time, solution.iterations,
                                    "; ".join(notes), gate=gate, **common)

    def _gate(self, candidate: MPIWeights) -> GateDecision:
        """Compare ``candidate`` with the weights in effect on the newest databases (Eq. 9's cost)."""
        if not self.validation_gate:
            return GateDecision()
        if self.weights_ is None:
            return GateDecision("first")
        validation = DatabaseMatrices.zeros(self.structure.n_parameters)
        for m in self._history:
            validation = validation + m
        per_sample = 2.0 / validation.n_samples         # cost() is 1/2 sum E^2
        c_new = validation.cost(candidate.vector) * per_sample
        c_old = validation.cost(self.weights_.vector) * per_sample
        verdict = "accepted" if c_new <= (1.0 + self.gate_margin) * c_old else "rejected"
        return GateDecision(verdict, c_new, c_old, len(self._history))

    def _project_sign_bounds(self, w: np.ndarray) -> np.ndarray:
        """Set sign-constrained weights that sit on their bound within solver accuracy to exactly 0."""
        w = w.copy()
        n = self.structure.n_play - 1
        n_s = self.structure.n_superposition
        for block in (slice(0, n), slice(n + n_s, n + n_s + self.structure.n_creep)):
            part = w[block]
            part[(part < 0) & (part > -1e-7)] = 0.0
            w[block] = part
        return w
