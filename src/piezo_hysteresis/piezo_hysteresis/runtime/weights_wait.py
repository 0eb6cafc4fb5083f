# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Holding the desired samples at which new weights are due until they have arrived.

Faster than real time the loop is a simulation, and a run should be the offline
computation whatever the machine's speed: database i's weights take effect at sample
(i + 1) N_k + weights_delay, so the compensator holds the desired chunk holding that sample
until the identifier has answered for database i (weights taken, held back by its gate, or
rejected), at most ``wait_s`` of wall time. In real time ``wait_s`` = 0: nothing is held.
"""
from __future__ import annotations

import collections
from typing import Any, Iterator


class WeightsWait:
    """The desired chunks held for due weights, and which databases have been answered.

    Parameters
    ----------
    wait_s : float
        Longest hold [s, wall time]; 0 = never hold.
    weights_delay : int
        Samples after a database's end at which its weights take effect; -1 = on arrival
        (nothing is ever due).
    database_size : int
        N_k.
    """

    def __init__(self, wait_s: float, weights_delay: int, database_size: int):
        self.wait_s, self.weights_delay, self.database_size = float(wait_s), int(weights_delay), int(database_size)
        self.held: collections.deque = collections.deque()   # (first, n, item), oldest first
        self.held_since = 0.0
        self.released_at = 0.0          # when a hold last ended: the pause was this node's, not the sensor's
        self.answered = -1              # newest database whose weights (or refusal) arrived
        self.first_commanded: int | None = None
        self.waits = 0                  # holds started
        self.timeouts = 0               # holds ended by wait_s

    def due(self, first: int, count: int) -> int | None:
        """The database whose weights are due within samples first .. first + count - 1 and not answered."""
        if self.wait_s <= 0 or self.weights_delay < 0 or self.first_commanded is None:
            return None
        last = first + count - 1
        n_k = self.database_size
        i = (last - self.weights_delay) // n_k - 1
        # Only databases this node has commanded from their first sample on are its own.
        if i < 0 or i <= self.answered or i * n_k < self.first_commanded:
            return None
        return i if first <= (i + 1) * n_k + self.weights_delay <= last else None

    def commanded(self, first: int) -> None:
        """Note that this node commands sample ``first`` (the first call fixes where it started)."""
        if self.first_commanded is None:
            self.first_commanded = int(first)

    def hold(self, first: int, count: int, item: Any, now: float) -> bool:
        """Hold ``item`` (a desired chunk) if weights are due in it or chunks before it wait; True if held."""
        if not self.held and self.due(first, count) is None:
            return False
        if not self.held:
            self.held_since = now
            self.waits += 1
        self.held.append((int(first), int(count), item))
        return True

    def answer(self, database_index: int) -> None:
        """The identifier answered for ``database_index`` (or it will never come): nothing waits for it."""
        self.answered = max(self.answered, int(database_index))

    def release(self, now: float) -> Iterator[tuple[Any, int | None]]:
        """Yield the held chunks that may be commanded now, oldest first, each with the database
        whose wait timed out at it (None if none did). Command each before taking the next.
        """
        while self.held:
            first, count, item = self.held[0]
            due = self.due(first, count)
            if due is not None:
                if now - self.held_since < self.wait_s:
                    return
                self.timeouts += 1
                self.answer(due)
            self.held.popleft()
            self.held_since = self.released_at = now
            yield item, due
