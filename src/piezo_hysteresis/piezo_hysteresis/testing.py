# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Test helpers without ROS: random valid MPI weights and desired signals with dwells.

Used by this package's tests and by the tests of the packages built on it (piezo_ros, the
nodes); ROS test helpers are in ``piezo_ros.testing``.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis.model.thresholds import paper_structure
from piezo_hysteresis.model.weights import MPIWeights

#: A small structure (6 plays, 7 superposition operators, 4 creep operators) that tests run fast on.
STRUCTURE = paper_structure(max_abs_input=5.0, y_min=-4.0, y_max=4.0, sample_time=1e-3,
                            n_play=6, n_superposition=7, n_creep=4, n_eigenvalues=4)


def random_weights(rng: np.random.Generator, structure=STRUCTURE, creep_scale=0.3) -> MPIWeights:
    """Weights that satisfy Kuhnen's constraints, with negative outer superposition weights allowed."""
    play = np.concatenate([[1.0], rng.uniform(0.0, 0.5, structure.n_play - 1)])
    c = structure.superposition_centre
    slopes = rng.uniform(0.2, 1.5, structure.n_superposition)  # partial sums from the centre outwards
    sup = np.empty(structure.n_superposition)
    sup[c] = slopes[c]
    sup[c + 1:] = np.diff(slopes[c:])
    sup[:c] = np.diff(slopes[:c + 1][::-1])[::-1]
    creep = rng.uniform(0.0, creep_scale, structure.n_creep)
    return MPIWeights(structure, play, sup, creep).validate()


def segments_signal(segments, sample_time=1e-3) -> np.ndarray:
    """Piecewise signal from (target, move_samples, dwell_samples): smooth moves, flat dwells."""
    out = [np.array([0.0])]
    level = 0.0
    for target, move, dwell in segments:
        s = np.linspace(0.0, 1.0, move + 1)[1:]
        out.append(level + (target - level) * (10 * s**3 - 15 * s**4 + 6 * s**5))
        out.append(np.full(dwell, target))
        level = target
    return np.concatenate(out)
