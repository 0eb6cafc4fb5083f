# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The baseline every verdict must beat: the plain play-operator fit (:func:`plain_play_baseline`)."""
from __future__ import annotations

import numpy as np

from piezo_hysteresis.identification.recording_fit import fit_plain_play

from ..signals import driven_from


def plain_play_baseline(x: np.ndarray, y: np.ndarray, train: slice, lead_margin: int = 1000) -> np.ndarray:
    """The unconstrained 11-weight play-operator least-squares fit, prediction of the whole recording (N,)."""
    return fit_plain_play(x, y, driven_from(x, train, lead_margin), train.stop).prediction
