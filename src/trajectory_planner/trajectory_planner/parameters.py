# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The planner node's parameters: name, default, meaning with unit, range (one home).

The node declares them (ranges as ROS parameter descriptors); ``config/planner.yaml`` gives
the shipped values.
"""
from piezo_hysteresis.runtime.parameters import AXIS, FRAME_ID, SAMPLE_TIME, Spec

SPECS = (
    AXIS, SAMPLE_TIME, FRAME_ID,
    Spec("final_states", [-3.0, -1.0, 0.0, 1.0, 3.0], "Final states y_{d,f} in the sensor's unit (any range "
         "and offset; the paper's sets are in sensor volts about 0)"),
    Spec("start", 0.0, "y_d before the first move, in the sensor's unit (for an output with an offset: the "
         "reading at the centre of the range)", -1e12, 1e12),
    Spec("move_time_min", 0.4, "Shortest quintic move [s]", 1e-3, 100.0),
    Spec("move_time_max", 1.2, "Longest quintic move [s]", 1e-3, 100.0),
    Spec("dwell_time_min", 0.3, "Shortest dwell [s]", 0.0, 100.0),
    Spec("dwell_time_max", 1.0, "Longest dwell [s]", 0.0, 100.0),
    Spec("order", "random", "Order of the final states", choices=("cyclic", "random")),
    Spec("seed", 0, "Seed of move/dwell times and random order", 0, 2**31 - 1),
    Spec("duration", 60.0, "Length of the run [s]; 0 = endless", 0.0, 1e6),
    Spec("rate_factor", 1.0, "Simulated seconds per wall second (1 = real time)", 0.01, 100.0),
    Spec("chunk_size", 10, "Samples per message", 1, 10000),
    Spec("max_lead", 4.0, "Publish at most this much trajectory past the next sample the compensator reports it "
         "will command (its /diagnostics), then wait: a loop slower than its rate factor is delayed, not "
         "truncated by the streams' depth [s]; 0 = no bound", 0.0, 100.0),
    Spec("start_when", ["desired:1"], "Before sample 0, wait until each 'topic:n' has n subscribers matched to this "
         "node's endpoint on it (the graph's count for other topics), and each 'ready:NODE' has announced on "
         "/loop_ready that its own endpoints are matched (the readiness handshake)"),
    Spec("start_delay", 0.0, "Further wall time after start_when is met [s] (not needed with the handshake)",
         0.0, 60.0),
    Spec("exit_when_done", True, "Exit after the last sample of a finite run"),
    Spec("resume", True, "Started while the compensator is commanding (a restart mid-run): continue after the last "
         "commanded sample instead of starting at 0"),
    Spec("resume_timeout", 3.0, "With resume: after start_when is met, the longest wait for the compensator's "
         "/diagnostics (the next sample it will command, once a second), which says where a restarted planner "
         "resumes; without it the run starts at sample 0 [s]; 0: do not wait", 0.0, 30.0),
)
