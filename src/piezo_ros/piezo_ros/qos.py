# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop's QoS, defined once (rclpy is imported only when a profile is asked for).

Sample streams (SampleChunk, Database) are reliable and *transient_local* with a deep
history: a reader that matches a publisher late -- discovery between processes is
asynchronous, so the recorder may match the stage after the first chunks went out --
still receives them. Consumers therefore ignore chunks they have already seen.
Weights are state: reliable, transient_local, depth 1.
"""
STREAM_DEPTH = 1000      # chunks: 10 s of samples at chunk size 10 and 1 kHz
DATABASE_DEPTH = 100


def stream(depth: int = STREAM_DEPTH):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def latched():
    return stream(depth=1)


#: Readiness announcements (peers.READY_TOPIC) a reader keeps until its executor takes them:
#: one per node of the loop and more. With a depth of 1, one node's announcement, repeated in
#: step with the others' (a composed loop's timers fire together), was overwritten by theirs
#: time after time: the planner once waited 15 s for a node that had announced itself.
ANNOUNCEMENT_DEPTH = 100


def announcements():
    """For a reader of the latched announcements of many writers (the planner's)."""
    return stream(depth=ANNOUNCEMENT_DEPTH)
