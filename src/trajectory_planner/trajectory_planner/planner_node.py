# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run trajectory_planner planner`: y_d(k) in chunks, paced by a rate factor.

The trajectory (``pattern``, :mod:`trajectory_planner.patterns`): the paper's pick-and-place
(the default), a raster, Lissajous or spiral scan, or a user's file; refused with the reason
before anything moves if the stage cannot follow it.

On every tick the node publishes every chunk due by the wall clock times the rate factor
(:class:`~piezo_hysteresis.runtime.pacing.Pacer`: timers here drop missed periods), so the
sample indices are consecutive whatever the timer does, and it publishes at most
``max_lead`` seconds of samples past the next sample the compensator reports it will
command (the streams' depth is finite: a loop slower than its rate factor lost chunks).

A planner started again mid-run (after a crash) resumes instead of starting over: the
compensator's live ``/diagnostics`` (the next sample it will command, once a second) say
where it stopped, and the planner continues with that sample, its clock re-anchored there.
It waits for that status at most ``resume_timeout`` before sample 0 (a fresh run: the
compensator has commanded nothing). The compensator's ``<axis>/command`` history is no
source: Fast DDS does not reliably hand a late reader a topic's history
(eProsima/Fast-DDS#3822; a CI run's restarted planner heard none of it in 3.8 s), and the
subscription received every command chunk of the run. The trajectory goes on where it
stopped, delayed by the outage; the data-driven compensator and stage waited for it with
the amplifier holding its input.
"""
from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.node import Node

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.compensator_streams import NEXT_SAMPLE_KEY
from piezo_hysteresis.runtime.pacing import Pacer
from piezo_hysteresis.runtime.trajectory import Lookahead
from piezo_msgs.msg import SampleChunk
from piezo_ros import qos
from piezo_ros.messages import chunk_to_msg
from piezo_ros.node_support import axis_topics, compensator_status_name, declare, resolve_node_name, run_node, spin_once
from piezo_ros.peers import READY_TOPIC, listening, parse_waits
from trajectory_planner.parameters import SPECS
from trajectory_planner.patterns import trajectory_from



class PlannerNode(Node):
    def __init__(self, **node_options):
        super().__init__("planner", **node_options)
        p = declare(self, SPECS)
        if p["move_time_min"] > p["move_time_max"] or p["dwell_time_min"] > p["dwell_time_max"]:
            raise ModelError("move/dwell time ranges need min <= max")
        self.axis, self.sample_time, self.frame_id = p["axis"], p["sample_time"], p["frame_id"]
        self.chunk_size, self.rate_factor = p["chunk_size"], p["rate_factor"]
        self.exit_when_done = p["exit_when_done"]
        self.stream, what = trajectory_from(p)
        self.preview_samples = p["preview_samples"]
        self.total = math.inf if p["duration"] == 0 else int(round(p["duration"] / self.sample_time))
        self.source = Lookahead(self.stream, self.total)
        max_lead = int(round(p["max_lead"] / self.sample_time))
        self.pacer = Pacer(self.sample_time, self.rate_factor, self.chunk_size, self.total,
                           max(max_lead, self.chunk_size) if max_lead else 0)
        # The compensator's status comes once a second: by then the planner may be rate_factor
        # seconds further on. Beyond the streams' depth the bound would come too late.
        reach = (max_lead + self.rate_factor / self.sample_time) / self.chunk_size
        if max_lead and reach > qos.STREAM_DEPTH:
            self.get_logger().warning(
                f"max_lead {p['max_lead']:g} s at rate factor {self.rate_factor:g} reaches {reach:.0f} chunks "
                f"ahead, more than the streams keep ({qos.STREAM_DEPTH}): a slow compensator may lose chunks")
        self.wait_ready = {resolve_node_name(self, item.split(":", 1)[1]) for item in p["start_when"]
                           if item.startswith("ready:")}
        self.start_when = [(t if t.startswith("/") else self.resolve_topic_name(t), n)
                           for t, n in parse_waits([i for i in p["start_when"] if not i.startswith("ready:")],
                                                   "start_when")]
        self.heard_ready = set()
        self.start_delay = p["start_delay"]
        self.ready_at = None
        topic = axis_topics(self, self.axis)
        self.topic = topic(p["output_topic"])
        self.publisher = self.create_publisher(SampleChunk, self.topic, qos.stream())
        self._desired_name = self.publisher.topic_name
        if self.wait_ready:
            from std_msgs.msg import String
            self.create_subscription(String, READY_TOPIC, lambda msg: self.heard_ready.add(msg.data),
                                     qos.announcements())
        # Where to resume: the next sample the compensator will command, from its /diagnostics;
        # None until its status has come (or resume is off).
        self.resume_at: int | None = None
        self.resume_timeout = p["resume_timeout"] if p["resume"] else 0.0
        self._diagnostics = None
        if p["resume"] or max_lead:
            self._compensator_status = compensator_status_name(self.axis)
            self._diagnostics = self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self._keep_listening = bool(max_lead)
        self.done = False
        period = self.chunk_size * self.sample_time / self.rate_factor
        self.timer = self.create_timer(period, self._tick)
        self.get_logger().info(
            f"axis {self.axis}: {what}, "
            f"{'endless' if self.total == math.inf else f'{self.total} samples'}, chunk {self.chunk_size}, "
            f"rate factor {self.rate_factor:g}; waiting for "
            + ", ".join([f"{t}>={n}" for t, n in self.start_when] + [f"{n} ready" for n in sorted(self.wait_ready)]))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """The compensator's status of this axis: NEXT_SAMPLE_KEY = the next sample it will command."""
        for st in msg.status:
            if st.name != self._compensator_status:
                continue
            values = {kv.key: kv.value for kv in st.values}
            try:
                next_sample = int(values[NEXT_SAMPLE_KEY])
            except (KeyError, ValueError):
                continue
            # Deactivated (ros2 lifecycle), the compensator commands nothing on purpose and the stage
            # holds its input while the trajectory's time goes on: no reason to wait for it.
            self.pacer.consumer_at(next_sample, active=values.get("lifecycle_state", "active") == "active")
            if not self.pacer.started:
                self.resume_at = max(self.resume_at or 0, next_sample)

    def _waiting_for(self, topic: str, n: int) -> str | None:
        """Why ``topic:n`` of start_when is not met yet, or None."""
        if topic == self._desired_name:           # this node's own publisher: its peers listen
            if listening(self, [self.publisher], n):
                return None
            return f"{topic} has {self.publisher.get_subscription_count()} of {n} subscribers matched"
        known = self.count_subscribers(topic)     # another node's topic: the graph's count
        return None if known >= n else f"{topic} has {known} of {n} subscribers"

    def _pending(self) -> list[str]:
        """What sample 0 still waits for."""
        return ([why for why in (self._waiting_for(t, n) for t, n in self.start_when) if why]
                + [f"{name} not ready" for name in sorted(self.wait_ready - self.heard_ready)])

    def _ready(self) -> bool:
        pending = self._pending()
        if pending:
            self.get_logger().info("waiting: " + "; ".join(pending), throttle_duration_sec=5.0)
        return not pending

    @property
    def next_index(self) -> int:
        return self.pacer.next_index

    def _tick(self):
        if self.done:
            return
        now = time.monotonic()
        if not self.pacer.started:
            if self.ready_at is None:
                if not self._ready():
                    return
                self.ready_at = now
            if now < self.ready_at + self.start_delay:
                return
            if self.resume_timeout and self.resume_at is None \
                    and now < self.ready_at + self.start_delay + self.resume_timeout:
                return                   # the compensator's first status since this node started
            if self._diagnostics is not None and not self._keep_listening:
                self.destroy_subscription(self._diagnostics)    # (only the start needs it)
                self._diagnostics = None
            first = int(min(self.resume_at or 0, self.total))
            if first > 0:
                self.source.skip_to(first)
                self.get_logger().warning(f"the compensator has commanded samples up to {first - 1} (a planner "
                                          f"restarted mid-run): resuming at sample {first}")
            else:
                self.get_logger().info("subscribers ready: starting at sample 0")
            self.pacer.start(now, first)
        held_back = self.pacer.held_back
        for first, count, final in self.pacer.due(now):
            values, preview = self.source.chunk(first, count, self.preview_samples)
            msg = chunk_to_msg(SampleChunk(), self.axis, first, values, self.sample_time, final, preview)
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.frame_id
            self.publisher.publish(msg)
            if final:
                self.done = True
                self.get_logger().info(f"published all {self.next_index} samples")
        if self.pacer.held_back > held_back:
            self.get_logger().info(
                f"waiting for the compensator: it commands sample {self.pacer.consumer_next} next, the trajectory "
                f"is published up to {self.next_index - 1} (max_lead)", throttle_duration_sec=5.0)


def _spin_until_done(node: PlannerNode, executor, stopping) -> None:
    # One executor for the node's life: rclpy.spin_once(node) would add and remove the node
    # (and rebuild its wait set) at every wake-up, one per chunk.
    while not stopping() and not (node.done and node.exit_when_done):
        spin_once(executor, 0.1)
    if node.done and not stopping() and not node.publisher.wait_for_all_acked(Duration(seconds=5.0)):
        # Reliable delivery of the last chunks did not finish: a subscriber is gone or stuck.
        node.get_logger().warning("not every subscriber acknowledged the last chunks within 5 s")


def main(args=None):
    return run_node(PlannerNode, "planner", args, spin=_spin_until_done)


if __name__ == "__main__":
    sys.exit(main())
