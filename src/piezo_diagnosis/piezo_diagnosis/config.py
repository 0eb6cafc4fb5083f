# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Every threshold and setting of the diagnosis, in one place (fixed before any blind case ran)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DiagnosisConfig:
    """Decision thresholds and method settings; none was tuned on a blind study's scores.

    The split
        ``train_fraction``: the first part every fit sees; the rest is held out;
        ``min_train_travel``: but the first part holds at least this share of the drive's travel
        (a recording that opens with a hold).
    Accepting an effect (all must hold, on the held-out part unless said)
        ``alpha``: the improvement is significant against the sensor noise (per test; several
        candidates are tried per round); ``block_alpha``: and consistent over ``holdout_blocks``
        blocks (1: reported, not required); ``min_improvement``: the NRMSE falls by at least this
        fraction; ``bic_margin``: the training BIC falls by at least this; ``bound_tolerance``:
        no parameter within this fraction of its bound interval (not physical).
    Ties and what is tried again
        ``equivalence_p``: a passing candidate the winner does not beat at this level is its
        equivalent, if the two change the prediction alike (the cosine of their changes on the
        held-out part at least ``alike_cosine``); ``retry_p``: candidates of a round that
        improved at this level are tried again in the next; ``max_effects``: rounds at most.
    The candidates' fits
        ``scan_points``: points per parameter of the scan over a one-parameter candidate's whole
        range, and per each of a two-parameter one's (``judge.scan_starts``; least squares then
        searches from as many of the lowest-cost points as the candidate has starts of its own);
        ``joint_starts_searched``: the starts a joint fit over several recordings searches from
        (each costs a fit per recording); ``search_evaluations``: residual evaluations per
        search at most.
    The verdict
        ``structure_ratio``: a final residual above this times the noise floor is "structure
        that no candidate explains"; ``flag_ratio``: segments above this times the noise floor
        are flagged in the localisation.
    The nominal's own directions (the profile fit)
        ``huber_k``: Huber weights of the nominal's residual (in robust standard deviations);
        ``profile_rcond``: directions with a singular value below this fraction of the largest
        are not re-fitted; ``lead_margin``: the training part fitted starts where the drive
        starts, but at least this many samples before its end.
    Backfitting (the nominal identified again beside a candidate)
        ``backfit_iterations``: identifications at most; ``backfit_tolerance``: stop when no
        effect's signature moves by more than this fraction of its size.
    The nominal
        ``min_creep_time_constant``: its shortest creep time constant [s]: creep elements of a
        few samples act like an input lag and would absorb the delays, low-passes and rate
        effects the diagnosis is to find (the paper's structure starts at T_s).
    The simulation
        ``sim_noise_share``: a simulation whose own noise floor is above this fraction of its
        calibrated residual's is a measurement (a second real run): output-side effects then act
        on its noise-free surrogate, since smoothing its noise would count as an improvement
        (at 0.1 that gain is below 1 % of the noise variance).
    """

    train_fraction: float = 0.65
    min_train_travel: float = 0.5
    alpha: float = 1e-3
    block_alpha: float = 1.0
    holdout_blocks: int = 10
    min_improvement: float = 0.01
    bic_margin: float = 10.0
    bound_tolerance: float = 1e-3
    equivalence_p: float = 0.05
    retry_p: float = 0.05
    max_effects: int = 3
    alike_cosine: float = 0.5
    scan_points: tuple[int, tuple[int, int]] = (16, (10, 5))
    joint_starts_searched: int = 2
    search_evaluations: int = 60
    structure_ratio: float = 1.5
    flag_ratio: float = 3.0
    huber_k: float = 1.345
    profile_rcond: float = 1e-6
    lead_margin: int = 1000
    backfit_iterations: int = 3
    backfit_tolerance: float = 0.02
    min_creep_time_constant: float = 0.02
    sim_noise_share: float = 0.1
