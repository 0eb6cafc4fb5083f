# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_sim stage`: the simulated XYZ200M, driven by arriving command chunks.

Each axis answers every command chunk with a measured chunk of the same sample indices
(strain-gauge volts), so the loop can run faster than real time. The per-axis logic --
gaps held, replayed history not simulated, the actuator state kept across restarts
(``state_file``), the reports on ``<axis>/held_input`` -- is
:class:`piezo_hysteresis.sim.stage_axis.StageAxis`; this node converts its messages.
"""
from __future__ import annotations

import dataclasses
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from piezo_hysteresis import ModelError, warm_up
from piezo_hysteresis.sim.stage import AMPLIFIERS, AXES, AxisPlant
from piezo_hysteresis.sim.stage_axis import StageAxis
from piezo_msgs.msg import SampleChunk
from piezo_sim.parameters import SPECS, axis_specs
from piezo_ros import qos
from piezo_ros.lifecycle import ManagedNode
from piezo_ros.messages import chunk_to_msg, chunk_values, stamp_ns
from piezo_ros.node_support import OK, WARN, KeyedLog, declare, publish_diagnostics, run_node, status
from piezo_ros.peers import Peers, ReadyAnnouncer


class AxisChannel:
    """One axis' topics around its core (piezo_hysteresis.sim.stage_axis.StageAxis)."""

    def __init__(self, node: "StageNode", axis: str, plant: AxisPlant):
        self.node, self.axis = node, axis
        self.inactive = 0               # chunks that came while the node was deactivated: not simulated
        self.publisher = node.create_publisher(SampleChunk, f"{axis}/measured", qos.stream(),
                                               event_callbacks=node.peers.publisher_events())
        # A latched report reaches a reader that matched after it was written only unreliably
        # (late-joiner history, eProsima/Fast-DDS#3822: a restarted compensator missed it and
        # trusted its record): the newest report goes out again at every new match.
        self.last_held: tuple[int, float] | None = None
        self.held_publisher = node.create_publisher(
            SampleChunk, f"{axis}/held_input", qos.latched(),
            event_callbacks=node.peers.publisher_events(on_match=self._held_matched))
        self.core = StageAxis(axis, plant, self.publish_held, KeyedLog(node), born_ns=node.born_ns,
                              stale_tolerance_ns=node.stale_tolerance_ns, max_hold=node.max_hold_simulated,
                              coupled=self.coupled_displacement)
        if node.state_file:
            self.core.keep_state(node.state_file.format(axis=axis), node.state_max_age)
        node.create_subscription(SampleChunk, f"{axis}/command", self.on_command, qos.stream(),
                                 event_callbacks=node.peers.subscription_events())

    def on_command(self, msg: SampleChunk) -> None:
        if not self.node.active:
            self.inactive += 1
            return
        first = int(msg.first_sample_index)
        y = self.core.command(first, chunk_values(msg), stamp_ns(msg.header.stamp), msg.final)
        if y is None:
            return
        out = chunk_to_msg(SampleChunk(), self.axis, first, y, msg.sample_time, msg.final)
        out.header.stamp = self.node.get_clock().now().to_msg()
        out.header.frame_id = self.node.frame_id
        self.publisher.publish(out)

    def _held_matched(self, info) -> None:
        if info.current_count_change > 0 and self.last_held is not None:
            self.publish_held(*self.last_held)

    def publish_held(self, last_commanded: int, value: float) -> None:
        """On held_input: the last sample commanded and the input the amplifier holds since."""
        self.last_held = (int(last_commanded), float(value))
        out = chunk_to_msg(SampleChunk(), self.axis, last_commanded, np.array([value]),
                           self.core.plant.params.sample_time_s, False)
        out.header.stamp = self.node.get_clock().now().to_msg()
        out.header.frame_id = self.node.frame_id
        self.held_publisher.publish(out)

    def coupled_displacement(self, first: int, count: int) -> np.ndarray | None:
        """The coupling axis' displacement over samples first..first+count-1 (cross_coupling)."""
        source = self.core.plant.params.coupling_axis
        if not self.core.plant.params.coupling_gain or source not in self.node.channels:
            return None
        return self.node.channels[source].core.displacement_over(first, count)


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
        self.peers = Peers(self)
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
        self.readiness = ReadyAnnouncer(self, p["ready_when"], self.peers)

    def destroy_node(self):
        for channel in getattr(self, "channels", {}).values():     # none if never configured
            channel.core.close()        # ended cleanly: nothing for a successor to resume
        return super().destroy_node()

    def report_holds(self) -> None:
        for channel in self.channels.values():
            channel.core.check_stopped()

    def publish_diagnostics(self) -> None:
        statuses = []
        for axis, channel in self.channels.items():
            ch = channel.core
            bad = ch.gaps or ch.repeats or ch.rejected
            statuses.append(status(f"piezo_sim: axis {axis}", self.frame_id, WARN if bad else OK,
                                   "command gaps or rejected commands" if bad else "ok",
                                   {"samples": ch.samples, "gaps": ch.gaps, "repeats": ch.repeats,
                                    "stale_commands": ch.stale, "non_finite_commands": ch.rejected,
                                    "held_reports": ch.held_reports, "inactive_commands": channel.inactive,
                                    "lifecycle_state": self.lifecycle_state}))
        publish_diagnostics(self, self.diagnostics_pub, statuses)


def main(args=None):
    return run_node(StageNode, "stage", args)


if __name__ == "__main__":
    sys.exit(main())
