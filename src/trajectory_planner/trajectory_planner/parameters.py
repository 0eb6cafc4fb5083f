# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The planner node's parameters: name, default, meaning with unit, range (one home).

The node declares them (ranges as ROS parameter descriptors); ``config/planner.yaml`` gives
the shipped values.
"""
from piezo_hysteresis.runtime.parameters import AXIS, FRAME_ID, SAMPLE_TIME, Spec
from trajectory_planner.patterns import PATTERNS

SPECS = (
    AXIS, SAMPLE_TIME, FRAME_ID,
    Spec("pattern", "pick_and_place", "The trajectory: the paper's pick-and-place, a raster, Lissajous or spiral "
         "scan (scan_* parameters), or a user's y_d from trajectory_file", choices=PATTERNS),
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
    Spec("preview_samples", 0, "Each desired chunk also carries y_d of this many samples after it, for a "
         "compensator that inverts dynamics with preview (its dynamics_file says how many it needs)", 0, 100_000),
    Spec("max_lead", 4.0, "Publish at most this much trajectory past the next sample the compensator reports it "
         "will command (its /diagnostics), then wait: a loop slower than its rate factor is delayed, not "
         "truncated by the streams' depth [s]; 0 = no bound", 0.0, 100.0),
    Spec("start_when", ["desired:1"], "Before sample 0, wait until each 'topic:n' has n subscribers matched to this "
         "node's endpoint on it (the graph's count for other topics), and each 'ready:NODE' has announced on "
         "/loop_ready that its own endpoints are matched (the readiness handshake)"),
    Spec("start_delay", 0.0, "Further wall time after start_when is met [s] (not needed with the handshake)",
         0.0, 60.0),
    Spec("scan_axes", ["x", "y"], "The axes a scan moves together, the raster's fast axis first; each axis' "
         "planner plays its own coordinate"),
    Spec("scan_centre", [0.0, 0.0], "A scan's centre per scan axis, in the sensor's unit"),
    Spec("scan_amplitude", [2.0, 2.0], "Half a scan's extent per scan axis, in the sensor's unit"),
    Spec("ramp_time", 0.5, "A scan blends from rest at its centre into the pattern over this time [s]", 0.0, 60.0),
    Spec("line_rate", 10.0, "Raster: lines per second, one each way per triangle period [Hz]", 0.1, 200.0),
    Spec("lines", 16, "Raster: lines per frame (the slow axis goes up in as many lines, then back)", 2, 1_000_000),
    Spec("turnaround", 0.1, "Raster: fraction of a line over which the fast axis turns (constant deceleration)",
         0.0, 0.99),
    Spec("slow_axis", "step", "Raster: the slow axis steps one line pitch during each turnaround, or ramps",
         choices=("step", "ramp")),
    Spec("frequencies", [10.0, 11.0], "Lissajous: frequency per scan axis [Hz]"),
    Spec("phases", [0.0, 1.5707963267948966], "Lissajous: phase per scan axis [rad]"),
    Spec("revolutions_per_s", 20.0, "Spiral: turns per second [Hz]", 0.01, 1000.0),
    Spec("spiral_period", 2.0, "Spiral: the radius goes out and back in over this time [s]", 0.01, 1e4),
    Spec("trajectory_file", "", "pattern file: a CSV with header t,y at the loop's sample time (y in the sensor's "
         "unit); after its last sample the last value is held"),
    Spec("trajectory_column", "y", "pattern file: the column played (y: a y_d the compensator tracks; x: a drive "
         "sent open loop with output_topic command)", choices=("y", "x")),
    Spec("output_topic", "desired", "The topic the samples go to: desired (the compensator tracks them) or command "
         "(the stage gets them as its drive, open loop)", choices=("desired", "command")),
    Spec("y_limits", [-10.0, 10.0], "The stage's output range [sensor unit]: a trajectory outside it is refused "
         "before anything moves"),
    Spec("max_rate", 1333.0, "Fastest |dy_d/dt| the compensator's slew limit allows (slew rate x the stage's "
         "gain; 1000 V/s x 4/3 for the XYZ200M) [sensor unit/s]: a faster trajectory is refused; 0 = unchecked",
         0.0, 1e9),
    Spec("exit_when_done", True, "Exit after the last sample of a finite run"),
    Spec("resume", True, "Started while the compensator is commanding (a restart mid-run): continue after the last "
         "commanded sample instead of starting at 0"),
    Spec("resume_timeout", 3.0, "With resume: after start_when is met, the longest wait for the compensator's "
         "/diagnostics (the next sample it will command, once a second), which says where a restarted planner "
         "resumes; without it the run starts at sample 0 [s]; 0: do not wait", 0.0, 30.0),
)
