# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Desired chunks held until the compensator may send its first command.

Commands sent before the stage's reader has matched the command publisher are not reliably
delivered to it later (late-joiner history, eProsima/Fast-DDS#3822), and a stage that
misses them holds its input through them. So the compensator holds what comes until every
subscriber the graph knows has matched (and a restart knows where to resume), at most
``capacity`` samples (the oldest chunks go first, counted).
"""
from __future__ import annotations

import collections
from typing import Any


class StartGate:
    """Items (desired chunks) of ``count`` samples each, held until :meth:`open`."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.items: collections.deque = collections.deque()
        self.samples = 0
        self.dropped = 0
        self.opened = False

    def hold(self, item: Any, count: int) -> None:
        self.items.append((item, int(count)))
        self.samples += int(count)
        while self.samples > self.capacity:
            self.dropped += 1
            self.samples -= self.items.popleft()[1]

    @property
    def waiting(self) -> bool:
        return not self.opened and bool(self.items)

    def open(self) -> list:
        """Open for good; the held items, oldest first."""
        self.opened = True
        items = [item for item, _ in self.items]
        self.items.clear()
        self.samples = 0
        return items
