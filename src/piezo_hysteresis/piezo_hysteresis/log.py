# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""How the core's stream objects report what happened, without a logger of their own.

``log(level, key, text)``: level "info", "warning" or "error"; messages of one key may be
throttled together (a gap repeated every chunk), different keys never, and the key ""
never (one message per event: a database answered). A node passes its logger through
``piezo_ros.node_support.KeyedLog``.
"""
from __future__ import annotations

from typing import Callable

Log = Callable[[str, str, str], None]


def no_log(level: str, key: str, text: str) -> None:
    """A :data:`Log` that drops everything."""
    return None
