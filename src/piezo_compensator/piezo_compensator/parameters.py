# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator node's parameters: name, default, meaning with unit, range (one home).

The node declares them (ranges as ROS parameter descriptors); ``config/compensator.yaml``
gives the shipped values and ``FeedforwardCompensator.from_params`` /
``CompensatorStreams.from_params`` read them, in the node and the offline runs alike.
"""
from piezo_hysteresis.runtime.parameters import AXIS, FRAME_ID, MODEL, READY_WHEN, SAMPLE_TIME, Spec

SPECS = (
    AXIS, SAMPLE_TIME, FRAME_ID, READY_WHEN, *MODEL,
    Spec("nominal_gain", 4.0 / 3.0, "y per x before the first weights [V/V] (XYZ200M: 20 V sensor / 15 V input)",
         1e-6, 1e6),
    Spec("x_min", -7.5, "Lowest command: amplifier input range [V]", -1e3, 1e3),
    Spec("x_max", 7.5, "Highest command: amplifier input range [V]", -1e3, 1e3),
    Spec("rest_input", 0.0, "The amplifier input before the first command [V] (0: off; a unipolar stage held at "
         "its working point: the centre of its range), moved into [x_min, x_max]: the model starts relaxed there "
         "and the first command is slew-limited from it", -1e3, 1e3),
    Spec("slew_rate", 1000.0, "Largest rate of change of the command [V/s] (1 V per sample at 1 kHz; "
         "an assumption: set your amplifier's)", 1e-3, 1e9, live=True),
    Spec("database_size", 1000, "Samples N_k per database", 10, 10_000_000),
    Spec("slope_eps", 1e-3, "Required lower bound of incoming inverse-superposition slopes", 0.0, 1e3),
    Spec("weights_delay", 100, "New weights take effect this many samples after the end of their database "
         "(a fixed point of the sample stream, so runs are reproducible); -1 = on arrival", -1, 1_000_000),
    Spec("weights_wait", 0.0, "Hold the desired sample at which a database's weights are due until they have "
         "arrived, at most this long [s, wall time]; 0 = never hold (real time). With it a ROS run is the "
         "offline computation whatever the machine's speed (run_loop sets it for rate factors > 1)", 0.0, 60.0),
    Spec("measurement_timeout", 0.5, "Measurements missing longer than this [s, wall time] end the "
         "database being filled: no database mixes data from before and after a sensor silence (on a real "
         "stage the input is held and creep goes on meanwhile). 0 = off, for a stage whose time advances "
         "only with its commands (the simulated one): there the sample indices alone say what was lost", 0.0, 1e6),
    Spec("history_samples", 65536, "Commands kept for pairing with late measurements", 1024, 10_000_000),
    Spec("causality_tolerance", 0.5, "A measurement stamped more than this before the command this node sent "
         "for its samples answers another command (a predecessor's, replayed after a restart) and goes into no "
         "database [s]; allows for clock offsets between hosts", 0.0, 1e6),
    Spec("dynamics_file", "", "dynamics.yaml (diagnose writes it, or your own): a delay, an amplifier low-pass and "
         "a resonance around the hysteresis, inverted with the desired chunks' preview (runtime/preview.py); the "
         "amplifier limits and slew stay hard. Empty: none"),
    Spec("learning_period", 0, "Learn a correction across the periods of a periodic scan (iterative learning "
         "control on the measured error, runtime/learning.py): samples per period (a raster's fast axis: two "
         "lines); 0 = off. Learns from database 3 on; with the dynamics compensated (dynamics_file)", 0, 10_000_000),
    Spec("learning_gain", 0.5, "Learning gain: the share of a period's repeating error corrected in the next",
         0.01, 1.0),
    Spec("learning_cutoff", 0.4, "Learning filter cutoff as a fraction of the sample rate (0.4: 400 Hz at 1 kHz): "
         "nothing faster is learnt", 0.001, 0.49),
    Spec("learning_lead", 0, "Samples the error is taken ahead (the loop's remaining lag)", 0, 100_000),
    Spec("handover_file", "", "Restart handover record, rewritten after every command chunk (a memory-mapped "
         "file on local disk or tmpfs); a compensator started after its predecessor died resumes from it with "
         "the stage's hysteresis state. Empty: no handover"),
    Spec("handover_wait", 3.0, "After a restart, how long the first command waits for the stage's report of "
         "the input it holds (<axis>/held_input), which says whether the predecessor's last chunk reached it; "
         "after that the record is trusted as written [s, wall time]", 0.0, 60.0),
    Spec("handover_max_age", 10.0, "A record older than this is not resumed: the stage may have been "
         "restarted or moved since [s]", 0.0, 1e6),
    Spec("max_hold_simulated", 60_000, "Samples without a command are tracked as the amplifier holding its input, "
         "up to this many (creep has settled by then) [samples]", 1, 10_000_000),
    Spec("initial_weights", "", "Weights file (experiment recording, the identifier's weights_file, diagnose) to "
         "compensate with from the first sample; its model structure must equal this node's. Empty: nominal gain "
         "until the first identified weights"),
)
