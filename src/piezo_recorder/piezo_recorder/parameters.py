# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The recorder node's parameters: name, default, meaning with unit, range (one home).

The node declares them (ranges as ROS parameter descriptors); ``config/recorder.yaml`` gives
the shipped values.
"""
from piezo_hysteresis.runtime.parameters import READY_WHEN, Spec

DEFAULT_TOPICS = [
    "x/desired:piezo_msgs/msg/SampleChunk", "x/command:piezo_msgs/msg/SampleChunk",
    "x/measured:piezo_msgs/msg/SampleChunk", "x/database:piezo_msgs/msg/Database",
    "x/weights:piezo_msgs/msg/Weights", "/diagnostics:diagnostic_msgs/msg/DiagnosticArray",
]

SPECS = (
    READY_WHEN,
    Spec("output", "", "Bag directory to create (must not exist)"),
    Spec("topics", DEFAULT_TOPICS, "Topics to record as 'topic:package/msg/Type[:volatile|:transient_local]'"),
    Spec("storage", "mcap", "Storage plugin", choices=("mcap", "sqlite3")),
    Spec("stop_on_final", [], "Stop once a SampleChunk with final=true has arrived on each of these topics (one per "
         "axis; [] = never)"),
    Spec("drain_time", 1.0, "Quiet time (no message but /diagnostics) that ends the drain after a stop request [s]",
         0.0, 60.0),
    Spec("split_seconds", 0.0, "Close the bag and start the next part after this long (0 = one bag); "
         "closed parts survive a SIGKILL [s]", 0.0, 86400.0),
)
