# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Candidates fitted side by side on forked processes (one diagnosis' round, or a joint one's).

The recordings' states are large and hold closures; forked workers inherit them instead of
receiving them pickled. Each result comes back without its candidate (whose functions do not
pickle) and gets it again here.
"""
from __future__ import annotations

import dataclasses
import multiprocessing
from typing import Callable

from .candidates import Candidate, by_name

_ACTIVE: tuple | None = None      # (function, shared arguments) a forked worker runs


def _in_worker(name: str):
    function, shared = _ACTIVE
    return name, dataclasses.replace(function(*shared, by_name(name)), candidate=None)


def try_candidates(function: Callable, shared: tuple, pool: list[Candidate], jobs: int = 1, progress=None) -> list:
    """``function(*shared, candidate)`` for every candidate of ``pool`` (each independent), on
    ``jobs`` forked processes; the results in ``pool``'s order.
    """
    global _ACTIVE
    progress = progress or (lambda msg: None)
    if jobs == 1 or len(pool) == 1 or "fork" not in multiprocessing.get_all_start_methods():
        out = []
        for cand in pool:
            progress(f"trying {cand.name}")
            out.append(function(*shared, cand))
        return out
    _ACTIVE = (function, shared)
    try:
        with multiprocessing.get_context("fork").Pool(min(jobs, len(pool))) as workers:
            done = {}
            for name, result in workers.imap_unordered(_in_worker, [c.name for c in pool]):
                progress(f"tried {name}")
                done[name] = dataclasses.replace(result, candidate=by_name(name))
    finally:
        _ACTIVE = None
    return [done[c.name] for c in pool]
