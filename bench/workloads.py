# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Inputs shared by the benchmarks (bench/run.py) and the profiles (bench/hotspots.py)."""
from __future__ import annotations

import numpy as np

from piezo_experiments.closed_loop import run_closed_loop
from piezo_experiments.experiment import trajectory
from piezo_hysteresis import RecursiveIdentifier
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.sim.stage import Stage


def identified_weights(structure, seed=0):
    """Realistic weights: identified from 8 s of set B on the simulated stage."""
    y_d = trajectory("B", seed, 8.0)
    rec = run_closed_loop(y_d, Stage(seed=seed)["x"],
                          FeedforwardCompensator(structure, 4 / 3, (-7.5, 7.5), 1000, 1e-3),
                          RecursiveIdentifier(structure, 7))
    return [r.weights for r in rec.results if r.ok][-1]


def identifier_databases(count: int, n_k: int = 4000, seed: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` databases (x, y) of a random walk in x and a mildly nonlinear y, for the identifier."""
    rng = np.random.default_rng(seed)
    databases = []
    for _ in range(count):
        x = np.cumsum(rng.normal(0, 0.05, n_k)).clip(-2.7, 2.7)
        databases.append((x, 1.1 * x + 0.1 * np.tanh(x)))
    return databases
