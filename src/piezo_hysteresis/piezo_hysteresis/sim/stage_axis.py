# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""One simulated axis on its command stream, without ROS: what the stage node does per axis.

Command chunks are answered by sample index, so the loop runs at whatever pace the
commands come. A gap in the indices is the amplifier holding its last input for the
missing samples (time passes on a real stage too); a chunk sent before a restarted stage
existed is history its topic replays (its time has passed: not simulated); a non-finite
command never reaches the plant. Whenever the amplifier holds its input through samples it
was not commanded for, the axis says so (``held``): the compensator makes its operator
memory follow, or, restarted itself, learns where its predecessor stopped.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis._checks import ModelError
from piezo_hysteresis.log import Log
from piezo_hysteresis.runtime.desired_queue import replayed
from piezo_hysteresis.runtime.handover import HandoverWriter, read_handover
from piezo_hysteresis.sim.stage import AxisPlant, rest_input


class StageAxis:
    """A simulated axis answering command chunks with sensor readings of the same samples.

    Parameters
    ----------
    axis : str
    plant : AxisPlant
    held : callable
        ``held(last_commanded, value)``: the amplifier holds ``value`` [V] since the sample
        after ``last_commanded`` (the node publishes it on ``<axis>/held_input``).
    log : Log
    born_ns, stale_tolerance_ns : int
        When this stage started, and how much earlier a command may be stamped and still be
        live [ns]: an earlier one, before any live command, is replayed history.
    max_hold : int
        Longest command gap simulated as the input held [samples].

    The numbers are the stage node's parameters (``piezo_sim.parameters``: stale_tolerance,
    max_hold_simulated), given by whoever builds it.
    coupled : callable, optional
        ``coupled(first, count)`` -> the coupling axis' displacement over those samples
        [um] (cross_coupling), or None.
    """

    def __init__(self, axis: str, plant: AxisPlant, held, log: Log, *, born_ns: int, stale_tolerance_ns: int,
                 max_hold: int, coupled=None):
        self.axis, self.plant, self._held, self.log = axis, plant, held, log
        self.born_ns, self.stale_tolerance_ns, self.max_hold = int(born_ns), int(stale_tolerance_ns), int(max_hold)
        self._coupled = coupled or (lambda first, count: None)
        self.next_index = 0
        self.last_command = rest_input(plant.params)   # the amplifier input at rest
        self.last_displacement = (0, np.zeros(0))      # (first sample index, displacement [um])
        self.gaps = self.repeats = self.rejected = self.stale = self.samples = self.held_reports = 0
        self.final = False
        self.state_record: HandoverWriter | None = None
        self._live = False              # whether this process has simulated a command
        self._index_at_last_check = 0   # next_index at the previous check_stopped
        self._stop_reported = False

    def keep_state(self, path: str, max_age: float) -> None:
        """Resume the actuator's state from ``path`` if a predecessor died recently, and keep it
        there after every chunk (a real actuator keeps its state through a driver restart).
        """
        structure = self.plant.weights.structure
        found, why = read_handover(path, structure, self.axis, max_age)
        if found is None:
            self.log("info", "resume", f"axis {self.axis}: starting relaxed ({why})")
        else:
            self.plant.resume(found.state, found.last_command)
            self.next_index, self.last_command = found.next_sample_index, found.last_command
            self.log("warning", "resume", f"axis {self.axis}: resuming the actuator's state from {path} "
                     f"({found.age_s:.1f} s old): simulated up to sample {found.next_sample_index - 1}, input held at "
                     f"{found.last_command:.4f} V")
            self._report_held()
        try:
            self.state_record = HandoverWriter(path, structure, self.axis)
        except OSError as exc:
            raise ModelError(f"state_file {path!r} cannot be written: {exc}") from exc

    def _report_held(self) -> None:
        self.held_reports += 1
        self._held(self.next_index - 1, self.last_command)

    def command(self, first: int, x: np.ndarray, published_ns: int = 0, final: bool = False) -> np.ndarray | None:
        """Sensor readings for commands x of samples first .. first + n - 1; None if not simulated."""
        first = int(first)
        if not self._live and replayed(published_ns, self.born_ns, self.stale_tolerance_ns):
            self.stale += 1
            self.log("info", "stale", f"axis {self.axis}: command {first}.. was sent before this node started: "
                     "not simulated (the amplifier held its input)")
            return None
        x = np.asarray(x, dtype=np.float64)
        if not np.all(np.isfinite(x)):
            self.rejected += 1
            self.log("error", "non-finite", f"axis {self.axis}: non-finite command at {first} ignored; "
                     "the amplifier holds its input")
            x = np.where(np.isfinite(x), x, self.last_command)
        if first < self.next_index:
            self.repeats += 1
            return None
        if first > self.next_index:
            self.gaps += 1
            self.log("warning", "gap", f"axis {self.axis}: commands {self.next_index}..{first - 1} missing; "
                     "holding the last input")
            if self.next_index:
                self._report_held()
            # The actuator holds its input through the gap; beyond max_hold only the first
            # max_hold samples are simulated (creep has all but settled, memory stays bounded).
            self.plant.run(np.full(min(first - self.next_index, self.max_hold), self.last_command))
        y_um = self.plant.displacement_um(x, self._coupled(first, x.shape[0]))
        y = self.plant.sensor(y_um)
        self.last_displacement = (first, y_um)
        self.next_index = first + x.shape[0]
        self.final = bool(final)
        self.samples += x.shape[0]
        self._live = True
        if x.size:
            self.last_command = float(self.plant.clip_input(x[-1:])[0])
        if self.state_record is not None:
            self.state_record.write(self.next_index, self.last_command, self.plant.state, None, -1)
        return y

    def check_stopped(self) -> None:
        """Called periodically: report the held input once when the commands have stopped mid-run."""
        stopped = self.next_index == self._index_at_last_check
        self._index_at_last_check = self.next_index
        if not stopped:
            self._stop_reported = False
        elif self.next_index and not self.final and not self._stop_reported:
            self._report_held()
            self._stop_reported = True

    def displacement_over(self, first: int, count: int) -> np.ndarray:
        """This axis' latest displacement over samples first .. first + count - 1 [um], for an axis
        coupled to it: chunks of different axes arrive separately, so samples not simulated
        yet take the latest value (held), and the coupled axis never waits.
        """
        src_first, src_y = self.last_displacement
        if src_y.size == 0:
            return np.zeros(count)
        idx = np.clip(np.arange(first, first + count) - src_first, 0, src_y.size - 1)
        return src_y[idx]

    def close(self) -> None:
        """A clean end: the state record is marked closed (nothing for a successor to resume)."""
        if self.state_record is not None:
            self.state_record.close()
