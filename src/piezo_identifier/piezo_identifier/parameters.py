# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The identifier node's parameters: name, default, meaning with unit, range (one home).

The node declares them (ranges as ROS parameter descriptors); ``config/identifier.yaml`` gives
the shipped values.
"""
from piezo_hysteresis.runtime.parameters import AXIS, FRAME_ID, MODEL, READY_WHEN, SAMPLE_TIME, Spec

SPECS = (
    AXIS, SAMPLE_TIME, FRAME_ID, READY_WHEN, *MODEL,
    Spec("window_size", 50, "Databases N_t summed per solve (Eq. 9); the paper uses 1 and 7", 1, 10_000, live=True),
    Spec("slope_eps", 1e-3, "Lower bound of the inverse-superposition partial sums", 1e-12, 1e3),
    Spec("ridge", 0.0, "Tikhonov term relative to trace(A)/n (0 = the paper's QP)", 0.0, 1.0, live=True),
    Spec("forgetting_factor", 0.85, "Weight lambda^age of older databases in the window (1 = hard window)",
         1e-6, 1.0, live=True),
    Spec("weight_change_penalty", 0.0, "Penalty on ||w - w_prev||^2 relative to trace(A)/n (0 = the paper)",
         0.0, 1e3, live=True),
    Spec("min_excitation", 0.0, "Skip databases whose drive spans less than this share of the play range",
         0.0, 1.0, live=True),
    Spec("validation_gate", True, "Hold back new weights whose equation error on the gate_history newest "
         "databases exceeds that of the weights in effect by more than gate_margin (false = the paper)", live=True),
    Spec("gate_margin", 0.1, "Relative worsening the validation gate tolerates", 0.0, 100.0, live=True),
    Spec("gate_history", 20, "Databases the validation gate compares on (the newest, the window's included)",
         1, 10_000, live=True),
    Spec("eps_abs", 1e-10, "ProxQP absolute tolerance", 1e-14, 1e-2),
    Spec("max_iter", 10_000, "ProxQP iteration limit", 1, 10_000_000),
    Spec("weights_file", "", "Write the latest weights here (YAML, structure included; the compensator's "
         "initial_weights reads it) every save_every databases and on shutdown. Empty: none"),
    Spec("save_every", 10, "Databases between two writes of weights_file (0: on shutdown only)", 0, 1_000_000),
)
