# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""SIGINT and SIGTERM as a request to stop (:class:`StopRequest`).

Every executable of the project is a script of its own (``<package>/scripts/<name>``) whose
first lines make a signal end the process at once and quietly: a Ctrl-C while rclpy, numpy
and the compiled kernels still import left ``KeyboardInterrupt`` tracebacks, and nothing
runs yet that needs a clean-up. Then the program makes a :class:`StopRequest`: from there a
signal only asks to stop; the program stops at a point of its choosing (a node between two
callbacks, ``run_loop`` after its children), and a second signal during the clean-up is
ignored.
"""
from __future__ import annotations

import signal

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """SIGINT and SIGTERM set :attr:`signal` (the first one's number) instead of interrupting."""

    def __init__(self):
        self.signal: int | None = None
        for signum in SIGNALS:
            signal.signal(signum, self._request)

    def _request(self, signum, _frame) -> None:
        if self.signal is None:
            self.signal = signum

    def __bool__(self) -> bool:
        return self.signal is not None

    @staticmethod
    def ignore_further() -> None:
        """From now on signals are ignored (the clean-up must not be interrupted: Ctrl-C on
        ``ros2 launch`` reaches every node twice, from the terminal and from launch).
        """
        for signum in SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
