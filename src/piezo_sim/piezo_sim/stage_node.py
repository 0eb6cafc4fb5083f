# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_sim stage`: the simulated XYZ200M, driven by arriving command chunks.

Each axis answers every command chunk with a measured chunk of the same sample indices
(strain-gauge volts), so the loop can run faster than real time. A gap in the command
indices is simulated as the amplifier holding its last input for the missing samples
(time passes on a real stage too) and is counted on /diagnostics.

A stage started again mid-run (after a crash) does not answer the command history the
compensator's topic replays to it (transient_local): those commands' time has passed and
the amplifier held its input through them. It starts at the first command sent after it
started. A real actuator keeps its hysteresis and creep state through a driver restart; the
simulated one keeps it in ``state_file`` (a record per axis, rewritten after every chunk,
as the compensator's handover): a restarted stage resumes from it and simulates the outage
as the input held. Without it (or with a stale record) the restarted plant is relaxed.

Whenever its amplifier holds the input through samples it was not commanded for -- the
commands stop mid-run (the compensator died), a gap in them, a restart from the state
record -- an axis reports it on ``<axis>/held_input`` (latched; a one-sample chunk of the
command signal: the last sample it was commanded and its value). A restarted compensator
reads it to know which of its predecessor's commands reached the stage (a chunk published
just before a SIGKILL may never have left the process); a running one, to make its
operator memory follow the actuator's through the samples held.
"""
from __future__ import annotations

import dataclasses
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from piezo_hysteresis import ModelError, warm_up
from piezo_hysteresis.runtime.handover import HandoverWriter, read_handover
from piezo_hysteresis.sim.stage import AMPLIFIERS, AXES, AxisPlant, rest_input
from piezo_msgs.msg import SampleChunk
from piezo_sim.parameters import SPECS, axis_specs
from piezo_ros import qos
from piezo_ros.lifecycle import ManagedNode
from piezo_ros.messages import chunk_to_msg, chunk_values, stamp_ns
from piezo_ros.node_support import OK, WARN, ReadyAnnouncer, declare, publish_diagnostics, run_node, status


class AxisChannel:
    def __init__(self, node: "StageNode", axis: str, plant: AxisPlant):
        self.node, self.axis, self.plant = node, axis, plant
        self.next_index = 0
        self.gaps = 0
        self.repeats = 0
        self.rejected = 0
        self.stale = 0                  # replayed history chunks not simulated (a restarted stage)
        self.inactive = 0               # chunks that came while the node was deactivated: not simulated
        self.last_command = rest_input(plant.params)   # the amplifier input at rest
        self.samples = 0
        self.last_displacement = (0, np.zeros(0))   # (first sample index, displacement [um])
        self.publisher = node.create_publisher(SampleChunk, f"{axis}/measured", qos.stream())
        self.held_publisher = node.create_publisher(SampleChunk, f"{axis}/held_input", qos.latched())
        self._index_at_last_check = 0   # next_index at the previous report_hold
        self._hold_reported = False     # whether the current stop was reported
        self.held_reports = 0           # reports on held_input (stops, gaps, a resumed state)
        self._final = False
        self._live = False              # whether this process has simulated a command
        self.state_record = None
        if node.state_file:
            self._resume(node.state_file.format(axis=axis), node.state_max_age)
        node.create_subscription(SampleChunk, f"{axis}/command", self.on_command, qos.stream())

    def _resume(self, path: str, max_age: float) -> None:
        """Continue the actuator's state from a predecessor's record (if it died recently)."""
        structure = self.plant.weights.structure
        found, why = read_handover(path, structure, self.axis, max_age)
        if found is None:
            self.node.get_logger().info(f"axis {self.axis}: starting relaxed ({why})")
        else:
            self.plant.resume(found.state, found.last_command)
            self.next_index, self.last_command = found.next_sample_index, found.last_command
            # The amplifier held this input since: the compensator, which went on commanding,
            # makes its operator memory follow (it pairs this with the gap in the measurements).
            self.publish_held()
            self.node.get_logger().warning(
                f"axis {self.axis}: resuming the actuator's state from {path} ({found.age_s:.1f} s old): "
                f"simulated up to sample {found.next_sample_index - 1}, input held at {found.last_command:.4f} V")
        try:
            self.state_record = HandoverWriter(path, structure, self.axis)
        except OSError as exc:
            raise ModelError(f"state_file {path!r} cannot be written: {exc}") from exc

    def on_command(self, msg: SampleChunk) -> None:
        if not self.node.active:
            self.inactive += 1
            return
        first = int(msg.first_sample_index)
        published_ns = stamp_ns(msg.header.stamp)
        if not self._live and published_ns and published_ns < self.node.born_ns - self.node.stale_tolerance_ns:
            self.stale += 1
            self.node.get_logger().info(f"axis {self.axis}: command {first}.. was sent before this node started: "
                                        "not simulated (the amplifier held its input)", throttle_duration_sec=5.0)
            return
        x = chunk_values(msg)
        if not np.all(np.isfinite(x)):
            self.rejected += 1
            self.node.get_logger().error(f"axis {self.axis}: non-finite command at {first} ignored; "
                                         "the amplifier holds its input", throttle_duration_sec=5.0)
            x = np.where(np.isfinite(x), x, self.last_command)
        if first < self.next_index:
            self.repeats += 1
            return
        if first > self.next_index:
            self.gaps += 1
            self.node.get_logger().warning(f"axis {self.axis}: commands {self.next_index}..{first - 1} missing; "
                                           "holding the last input", throttle_duration_sec=5.0)
            if self.next_index:
                self.publish_held()
            # The actuator holds its input through the gap; beyond a minute only the first
            # minute is simulated (creep has all but settled, and memory stays bounded).
            self.plant.run(np.full(min(first - self.next_index, self.node.max_hold_simulated), self.last_command))
        y_um = self.plant.displacement_um(x, self.coupled_displacement(first, x.shape[0]))
        y = self.plant.sensor(y_um)
        self.last_displacement = (first, y_um)
        self.next_index = first + x.shape[0]
        self._final = bool(msg.final)
        self.samples += x.shape[0]
        self._live = True
        if x.size:
            self.last_command = float(self.plant.clip_input(x[-1:])[0])
        if self.state_record is not None:
            self.state_record.write(self.next_index, self.last_command, self.plant.state, None, -1)
        out = chunk_to_msg(SampleChunk(), self.axis, first, y, msg.sample_time, msg.final)
        out.header.stamp = self.node.get_clock().now().to_msg()
        out.header.frame_id = self.node.frame_id
        self.publisher.publish(out)

    def report_hold(self) -> None:
        """Called periodically: report the held input once when the commands have stopped mid-run."""
        stopped = self.next_index == self._index_at_last_check
        self._index_at_last_check = self.next_index
        if not stopped:
            self._hold_reported = False
        elif self.next_index and not self._final and not self._hold_reported:
            self.publish_held()
            self._hold_reported = True

    def publish_held(self) -> None:
        """Report on held_input: the last sample commanded (next_index - 1) and the input held since."""
        out = chunk_to_msg(SampleChunk(), self.axis, self.next_index - 1, np.array([self.last_command]),
                           self.plant.params.sample_time_s, False)
        out.header.stamp = self.node.get_clock().now().to_msg()
        out.header.frame_id = self.node.frame_id
        self.held_publisher.publish(out)
        self.held_reports += 1

    def coupled_displacement(self, first: int, count: int) -> np.ndarray | None:
        """The coupling axis' displacement over samples first..first+count-1 (cross_coupling).

        Chunks of different axes arrive separately; samples the coupling axis has not
        simulated yet take its latest displacement (held), so the coupled axis never waits.
        """
        source = self.plant.params.coupling_axis
        if not self.plant.params.coupling_gain or source not in self.node.channels:
            return None
        src_first, src_y = self.node.channels[source].last_displacement
        if src_y.size == 0:
            return np.zeros(count)
        idx = np.clip(np.arange(first, first + count) - src_first, 0, src_y.size - 1)
        return src_y[idx]


class StageNode(ManagedNode):
    HOLDS = "commands are not simulated (the amplifier holds its input)"

    def __init__(self, **node_options):
        super().__init__("stage", **node_options)

    def configure(self) -> None:
        warm_up()                       # compile the kernels before subscribing: the first data must not wait
        # Commands stamped before this node could subscribe are replayed history (a restart).
        self.born_ns = self.get_clock().now().nanoseconds
        p = declare(self, SPECS)
        axes = list(p["axes"])
        unknown = [a for a in axes if a not in AXES]
        if unknown or not axes:
            raise ModelError(f"parameter axes = {axes}: choose among {list(AXES)}")
        self.frame_id = p["frame_id"]
        self.max_hold_simulated = p["max_hold_simulated"]
        self.stale_tolerance_ns = int(p["stale_tolerance"] * 1e9)
        self.state_file, self.state_max_age = p["state_file"], p["state_max_age"]
        if self.state_file and len(axes) > 1 and "{axis}" not in self.state_file:
            raise ModelError(f"state_file {self.state_file!r} must contain {{axis}} for several axes")
        self.channels = {}
        for axis in axes:
            values = declare(self, list(axis_specs(axis, p["amplifier"])))
            fields = {k.split(".", 1)[1]: v for k, v in values.items()}
            fields["seed"] = int(fields["seed"]) + 1000 * p["seed"]
            params = dataclasses.replace(AMPLIFIERS[p["amplifier"]][axis], **fields)
            self.channels[axis] = AxisChannel(self, axis, AxisPlant(params))
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(1.0, self.publish_diagnostics)
        # Commands arrive every chunk (10 ms at 1 kHz) or faster: 0.2 s without one is a stop.
        self.create_timer(0.2, self.report_holds)
        self.get_logger().info(f"simulated XYZ200M axes {axes}, {p['amplifier']} amplifier: waiting for commands")
        self.readiness = ReadyAnnouncer(self, p["ready_when"])

    def destroy_node(self):
        for channel in getattr(self, "channels", {}).values():     # none if never configured
            if channel.state_record is not None:
                channel.state_record.close()    # ended cleanly: nothing for a successor to resume
        return super().destroy_node()

    def report_holds(self) -> None:
        for channel in self.channels.values():
            channel.report_hold()

    def publish_diagnostics(self) -> None:
        statuses = []
        for axis, ch in self.channels.items():
            bad = ch.gaps or ch.repeats or ch.rejected
            statuses.append(status(f"piezo_sim: axis {axis}", self.frame_id, WARN if bad else OK,
                                   "command gaps or rejected commands" if bad else "ok",
                                   {"samples": ch.samples, "gaps": ch.gaps, "repeats": ch.repeats,
                                    "stale_commands": ch.stale, "non_finite_commands": ch.rejected,
                                    "held_reports": ch.held_reports, "inactive_commands": ch.inactive,
                                    "lifecycle_state": self.lifecycle_state}))
        publish_diagnostics(self, self.diagnostics_pub, statuses)


def main(args=None):
    return run_node(StageNode, "stage", args)


if __name__ == "__main__":
    sys.exit(main())
