# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Fit models to a recording: the MPI model through the core identifier, and a plain play-operator baseline.

Both work on any recording: a drive of any range and sign (bipolar or unipolar), an output
in any unit with any offset, any length (long recordings are processed in pieces with
the operator state carried, so memory does not grow with the length).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezo_hysteresis.identification.identifier import RecursiveIdentifier
from piezo_hysteresis.identification.refine import refine_output_error
from piezo_hysteresis.identification.regressor import DatabaseMatrices, database_matrices, regressor
from piezo_hysteresis.metrics import nrmse_centred
from piezo_hysteresis.model.forward import simulate
from piezo_hysteresis.model.operators import play_batch
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.model.structure import ModelStructure, centred_input
from piezo_hysteresis.model.thresholds import play_thresholds, range_structure
from piezo_hysteresis.model.weights import MPIWeights

#: Samples per piece when a long recording is processed piecewise (memory ~ 30 MB per piece).
PIECE = 50_000
#: Most training samples the output-error refinement evaluates (every k-th beyond that).
REFINE_SAMPLES = 8_000


@dataclass(frozen=True)
class RecordingFit:
    """A model of y from x on a recording, with its prediction of the whole recording."""

    prediction: np.ndarray
    offset: float                     # output at the centre of the drive range from rest [output unit]
    weights: MPIWeights | None = None
    qp_prediction: np.ndarray | None = None   # the QP weights' prediction, before the refinement
    notes: str = ""
    creep_selection: dict | None = None       # validation NRMSE per number of creep eigenvalues

    def nrmse(self, y: np.ndarray, part: slice, prediction: np.ndarray | None = None) -> float:
        """Held-out error on ``part``, normalised by the spread of y about its mean there
        (invariant to the output's unit and offset; see metrics.nrmse_centred).
        """
        p = self.prediction if prediction is None else prediction
        return nrmse_centred(y[part], p[part])


def _pieces(stop: int, start: int = 0, piece: int = PIECE):
    for a in range(start, stop, piece):
        yield slice(a, min(a + piece, stop))


def creep_eigenvalue_count(train_samples: int, most: int = 6) -> int:
    """Creep eigenvalues whose time constant the training part can see.

    Time constants T_s, 10 T_s, 100 T_s, ... (Sec. 2.3); one longer than a third of the
    training part cannot be identified from it (its element is a nearly linear ramp there)
    and would extrapolate as drift, so the count stops below that, at ``most`` at most.
    """
    return int(max(1, min(most, np.floor(np.log10(max(train_samples / 3.0, 1.0))) + 1)))


def recording_structure(x: np.ndarray, y: np.ndarray, train: slice, sample_time: float, *, n_play: int = 11,
                        n_superposition: int = 11, n_creep: int = 11, n_eigenvalues: int | None = None,
                        output_unit: str = "", output_margin: float = 0.1, creep_first_decade: int = 0):
    """The model structure for a recording: the training part's drive range and output range.

    The output range is widened by ``output_margin`` of its half-span on each side (the
    paper's 3.3 V for a 3 V trajectory), so that the outermost superposition segment sees
    data; an offset weight is identified (the output's offset is unknown). The number of
    creep eigenvalues follows the training length (:func:`creep_eigenvalue_count`) unless
    given.
    """
    if n_eigenvalues is None:
        n_eigenvalues = creep_eigenvalue_count(train.stop - train.start)
    x_lo, x_hi = float(np.min(x[train])), float(np.max(x[train]))
    y_lo, y_hi = float(np.min(y[train])), float(np.max(y[train]))
    pad = output_margin * 0.5 * (y_hi - y_lo)
    return range_structure((x_lo, x_hi), (y_lo - pad, y_hi + pad), sample_time, n_play=n_play,
                           n_superposition=n_superposition, n_creep=n_creep, n_eigenvalues=n_eigenvalues,
                           output_unit=output_unit, offset=True, creep_first_decade=creep_first_decade)


def simulate_piecewise(weights: MPIWeights, x: np.ndarray, state: OperatorState, progress=None) -> np.ndarray:
    """Γ[x] from ``state`` piece by piece (memory independent of the length); shape (N,)."""
    out = np.empty(x.shape[0])
    for part in _pieces(x.shape[0]):
        out[part], state = simulate(weights, x[part], state)
        if progress is not None:
            progress(part.stop - part.start)
    return out


def _identify(x, y, lead_in: int, train_end: int, structure, refine: bool, tick):
    """QP on [lead_in, train_end), then (optionally) the output-error refinement.

    Returns (QP weights, final weights, the state before x[0], notes).
    """
    n, n_s, n_k = structure.n_play - 1, structure.n_superposition, structure.n_creep
    state = start_state = OperatorState.relaxed(structure, float(x[0]))
    for part in _pieces(lead_in):
        _, state = regressor(structure, x[part], np.zeros(part.stop - part.start), state)
        tick(part.stop - part.start)
    total = DatabaseMatrices.zeros(structure.n_parameters)
    # The refinement's loss is evaluated on every k-th training sample (at most REFINE_SAMPLES):
    # its cost stays bounded for long recordings, and the operator outputs stay exact.
    stride = max(1, -(-(train_end - lead_in) // REFINE_SAMPLES))
    plays, creeps = [], []
    for part in _pieces(train_end, lead_in):
        u = centred_input(structure, x[part])
        matrices, phi, state = database_matrices(structure, x[part], y[part], state)
        total = total + matrices
        if refine:   # the operator outputs are the regressor's play and creep columns
            keep = slice((-(part.start - lead_in)) % stride, None, stride)
            plays.append(np.column_stack([u[keep], phi[keep, :n]]))
            creeps.append(phi[keep, n + n_s:n + n_s + n_k])
        tick(part.stop - part.start)
    result = RecursiveIdentifier(structure, window_size=1).add_matrices(total)
    if not result.ok:
        raise RuntimeError(f"identification failed: {result.status}: {result.message}")
    notes = "QP (Eq. 9) on the training part"
    weights = result.weights
    if refine:
        ref = refine_output_error(weights, np.concatenate(plays), np.concatenate(creeps),
                                  y[lead_in:train_end:stride], slice(None))
        if ref.weights is not weights:
            weights = ref.weights
            notes += (f"; refined on the output error (Huber, sigma {ref.robust_scale:.3g}, {ref.evaluations} "
                      f"evaluations{f', every {stride}th sample' if stride > 1 else ''})")
        else:
            notes += f"; output-error refinement: {ref.message}"
    return result.weights, weights, start_state, notes


def select_creep_eigenvalues(x: np.ndarray, y: np.ndarray, lead_in: int, train_end: int, *, sample_time: float,
                             refine: bool = True, progress=None, **structure_options) -> tuple[int, dict]:
    """The number of creep eigenvalues (time constants T_s .. 10^(m-1) T_s) by validation
    inside the training part: fit on its first two thirds, predict its last third, keep the
    m with the smallest error there. The held-out part of the recording plays no part.

    Creep time constants the data cannot pin down extrapolate as drift; too few leave slow
    creep unexplained. Returns (m, {m: validation NRMSE about the mean}).
    """
    tick = progress or (lambda n: None)
    val_start = lead_in + 2 * (train_end - lead_in) // 3
    # Time constants up to ten times the training length (a longer one is a ramp there).
    most = max(1, creep_eigenvalue_count(30 * (train_end - lead_in)) - structure_options.get("creep_first_decade", 0))
    scores = {}
    for m in range(1, most + 1):
        structure = recording_structure(x, y, slice(lead_in, val_start), sample_time, n_eigenvalues=m,
                                        **structure_options)
        try:
            _, weights, state, _ = _identify(x, y, lead_in, val_start, structure, refine, tick)
        except RuntimeError:
            continue
        prediction = simulate_piecewise(weights, x[:train_end], state, tick)
        scores[m] = nrmse_centred(y[val_start:train_end], prediction[val_start:train_end])
    if not scores:
        raise RuntimeError("identification failed for every number of creep eigenvalues")
    return min(scores, key=scores.get), scores


def fit_mpi(x: np.ndarray, y: np.ndarray, lead_in: int, train_end: int, *, sample_time: float,
            output_unit: str = "", refine: bool = True, progress=None, n_eigenvalues: int | None = None,
            **structure_options) -> RecordingFit:
    """Identify the MPI model on ``[lead_in, train_end)`` and simulate the whole recording.

    The structure comes from the training part's ranges (:func:`recording_structure`), the
    number of creep eigenvalues from :func:`select_creep_eigenvalues` unless given. The
    operators start relaxed at x[0]; ``x[:lead_in]`` (e.g. an idle start) only advances
    their state. The training part is one database (Eq. 9 with N_t = 1), its matrices
    summed piece by piece; with ``refine`` the QP's weights are then refined on the
    output error (:mod:`piezo_hysteresis.identification.refine`), under the same constraints.

    The identification runs on the drive and the output normalised to the training
    ranges (centre 0, half-span 1), and the weights are mapped back to the recording's
    units exactly: so an offset, a unit or a shift of the drive changes the fit only by
    rounding (the QP's tolerances and the polish's rank decisions would otherwise see the
    unit).

    Parameters
    ----------
    x, y : ndarray, shape (N,)
        Drive [V] and output [any unit].
    progress : callable, optional
        Called with the number of samples processed (a tqdm update).

    Raises
    ------
    RuntimeError
        If the QP fails (the message says why).
    """
    physical = recording_structure(x, y, slice(lead_in, train_end), sample_time, output_unit=output_unit,
                                   n_eigenvalues=1, **structure_options)
    (x_lo, x_hi), (y_lo, y_hi) = physical.input_range, physical.output_range
    x_c, h_x, y_c, h_y = 0.5 * (x_lo + x_hi), 0.5 * (x_hi - x_lo), 0.5 * (y_lo + y_hi), 0.5 * (y_hi - y_lo)
    xn, yn = (x - x_c) / h_x, (y - y_c) / h_y
    fit = _fit_mpi_normalised(xn, yn, lead_in, train_end, sample_time=sample_time, refine=refine, progress=progress,
                              n_eigenvalues=n_eigenvalues, **structure_options)
    weights = to_physical(fit.weights, x_c, h_x, y_c, h_y, output_unit)
    return RecordingFit(y_c + h_y * fit.prediction, weights.output_offset, weights, y_c + h_y * fit.qp_prediction,
                        fit.notes, fit.creep_selection)


def to_physical(weights: MPIWeights, x_c: float, h_x: float, y_c: float, h_y: float, output_unit: str) -> MPIWeights:
    """Weights identified on x' = (x - x_c) / h_x and y' = (y - y_c) / h_y, in x and y.

    The operators scale with the signals (H_{h r}[h u] = h H_r[u]), so thresholds scale by
    h_x (play, creep) and h_y (superposition), w'_S by h_x / h_y and w_0 by h_x; play and
    creep weights and the eigenvalues are unchanged.
    """
    s = weights.structure
    (a, b), (c, d) = s.input_range, s.output_range
    structure = ModelStructure(s.play_thresholds * h_x, s.superposition_thresholds * h_y, s.creep_thresholds * h_x,
                               s.creep_eigenvalues, s.sample_time, output_unit,
                               (x_c + h_x * a, x_c + h_x * b), (y_c + h_y * c, y_c + h_y * d), s.offset)
    return MPIWeights(structure, weights.play, weights.superposition * (h_x / h_y), weights.creep,
                      weights.offset * h_x if s.offset else 0.0)


def _fit_mpi_normalised(x: np.ndarray, y: np.ndarray, lead_in: int, train_end: int, *, sample_time: float,
                        refine: bool = True, progress=None, n_eigenvalues: int | None = None,
                        **structure_options) -> RecordingFit:
    """:func:`fit_mpi` on signals already normalised to their training ranges."""
    tick = progress or (lambda n: None)
    selection = {}
    if n_eigenvalues is None:
        n_eigenvalues, selection = select_creep_eigenvalues(x, y, lead_in, train_end, sample_time=sample_time,
                                                            refine=refine, progress=tick, **structure_options)
    structure = recording_structure(x, y, slice(lead_in, train_end), sample_time, n_eigenvalues=n_eigenvalues,
                                    **structure_options)
    qp_weights, weights, start_state, notes = _identify(x, y, lead_in, train_end, structure, refine, tick)
    if selection:
        notes += (f"; {n_eigenvalues} creep eigenvalues, chosen by the error on the training part's last third ("
                  + ", ".join(f"{m}: {v:.4g}" for m, v in selection.items()) + ")")
    prediction = simulate_piecewise(weights, x, start_state, tick)
    qp_prediction = prediction if qp_weights is weights else simulate_piecewise(qp_weights, x, start_state)
    return RecordingFit(prediction, weights.output_offset, weights, qp_prediction, notes, selection)


def fit_plain_play(x: np.ndarray, y: np.ndarray, lead_in: int, train_end: int, n_play: int = 11) -> RecordingFit:
    """Least-squares ``y = c + sum_i w_i H_{r_i}[x]`` on the training part (unconstrained baseline).

    Thresholds ``i/(n+1) * max|x|`` over the training part and operators starting at 0, as
    the baseline has always been defined here: on a unipolar drive the operators above the
    half-span then act as one-sided dead zones, which an unconstrained fit uses freely.
    """
    train = slice(lead_in, train_end)
    r = play_thresholds(n_play - 1, float(np.max(np.abs(x[train]))))
    designs, state = [], np.zeros(n_play)
    for part in _pieces(x.shape[0]):
        plays = play_batch(x[part], r, state)
        state = plays[-1]
        designs.append(np.column_stack([plays, np.ones(plays.shape[0])]))
    design = np.concatenate(designs)
    coef = np.linalg.lstsq(design[train], y[train], rcond=None)[0]
    return RecordingFit(design @ coef, float(coef[-1]))


def drive_start(x: np.ndarray, fraction: float = 0.01) -> int:
    """Index of the first sample where the drive has left its initial level by more than
    ``fraction`` of its span (0 if it never rests): the end of an idle lead-in. A fraction
    of the span rather than any change, so a measured drive column with noise works too.
    """
    span = float(np.ptp(x))
    moving = np.flatnonzero(np.abs(x - x[0]) > fraction * span) if span > 0 else np.empty(0, dtype=int)
    return int(moving[0]) if moving.size else 0
