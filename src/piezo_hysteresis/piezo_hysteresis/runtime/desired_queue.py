# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The desired chunks the compensator holds before commanding them: one queue, three reasons.

- **Stale**: a chunk published before this node started is history its topic replays to a
  restarted reader; its time has passed (the stage held its input through it), and
  commanding it now would replay the outage as a burst. It is refused, not held.
- **The start gate**: commands sent before the stage's reader has matched the command
  publisher are not reliably delivered to it later (late-joiner history,
  eProsima/Fast-DDS#3822), and a stage that misses them holds its input through them. So
  nothing leaves until :meth:`DesiredQueue.open` (every peer listening, a restart knowing
  where to resume); at most ``capacity`` samples wait (the oldest chunks go first, counted).
- **Due weights**: faster than real time the loop is a simulation, and a run should be the
  offline computation whatever the machine's speed: database i's weights take effect at
  sample (i + 1) N_k + weights_delay, so the chunk holding that sample waits until the
  identifier has answered for database i (weights taken, held back by its gate, or
  rejected), at most ``wait_s`` of wall time; the chunks after it queue behind. In real time
  ``wait_s`` = 0: nothing waits for weights.

Everything leaves through :meth:`DesiredQueue.release`, oldest first.
"""
from __future__ import annotations

import collections
from typing import Any, Iterator


def replayed(published_ns: int, born_ns: int, tolerance_ns: int) -> bool:
    """A message stamped more than ``tolerance_ns`` before ``born_ns`` (when its reader started):
    history replayed to a restarted reader (0: not stamped, never replayed).
    """
    return bool(published_ns) and published_ns < born_ns - tolerance_ns


class DesiredQueue:
    """Desired chunks between their arrival and their command.

    Parameters
    ----------
    capacity : int
        Most samples held while the start gate is closed [samples].
    wait_s : float
        Longest wait for due weights [s, wall time]; 0 = never wait.
    weights_delay : int
        Samples after a database's end at which its weights take effect; -1 = on arrival
        (nothing is ever due).
    database_size : int
        N_k.
    born_ns, tolerance_ns : int
        When the node started, and how much earlier a chunk may be stamped and still be live [ns].
    """

    def __init__(self, capacity: int, wait_s: float, weights_delay: int, database_size: int, born_ns: int = 0,
                 tolerance_ns: int = 0):
        self.capacity = int(capacity)
        self.wait_s, self.weights_delay, self.database_size = float(wait_s), int(weights_delay), int(database_size)
        self.born_ns, self.tolerance_ns = int(born_ns), int(tolerance_ns)
        self.items: collections.deque = collections.deque()   # (first, count, item), oldest first
        self.samples = 0
        self.opened = False
        self.answered = -1              # newest database whose weights (or refusal) arrived
        self.first_commanded: int | None = None
        self.held_since = 0.0           # when the chunk at the head began to wait for weights
        self.released_at = 0.0          # when a wait for weights last ended: the pause was this node's
        self.stale = self.dropped = self.waits = self.timeouts = 0
        self._waiting = False

    # ------------------------------------------------------------------ in
    def offer(self, first: int, count: int, item: Any, published_ns: int = 0) -> bool:
        """Queue ``item`` (samples first .. first + count - 1); False if refused as stale."""
        if replayed(published_ns, self.born_ns, self.tolerance_ns):
            self.stale += 1
            return False
        self.items.append((int(first), int(count), item))
        self.samples += int(count)
        while not self.opened and self.samples > self.capacity:
            self.dropped += 1
            self.samples -= self.items.popleft()[1]
        return True

    def open(self) -> None:
        """The start gate opens for good: the peers listen and a restart knows where to resume."""
        self.opened = True

    @property
    def waiting_for_stage(self) -> bool:
        return not self.opened and bool(self.items)

    # ------------------------------------------------------------------ weights
    def commanded(self, first: int) -> None:
        """Note that this node commands sample ``first`` (the first call fixes where it started)."""
        if self.first_commanded is None:
            self.first_commanded = int(first)

    def answer(self, database_index: int) -> None:
        """The identifier answered for ``database_index`` (or it will never come): nothing waits for it."""
        self.answered = max(self.answered, int(database_index))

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

    # ------------------------------------------------------------------ out
    def release(self, now: float) -> Iterator[tuple[Any, int | None]]:
        """Yield the chunks that may be commanded now, oldest first, each with the database whose
        wait for weights timed out at it (None if none did). Command each before taking the next
        (commanding the first chunk is what makes later ones due).
        """
        if not self.opened:
            return
        while self.items:
            first, count, item = self.items[0]
            due = self.due(first, count)
            if due is not None:
                if not self._waiting:
                    self._waiting, self.held_since = True, now
                    self.waits += 1
                if now - self.held_since < self.wait_s:
                    return
                self.timeouts += 1
                self.answer(due)
            self.items.popleft()
            self.samples -= count
            if self._waiting:
                self._waiting, self.released_at = False, now
            yield item, due
