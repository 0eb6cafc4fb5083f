# piezo_identifier identifier: recursive QP over the N_t newest databases (paper Eq. 9).
/**/identifier:
  ros__parameters:
    axis: "x"          # quoted: YAML reads a bare y as a boolean
    frame_id: stage
    # Default: exponential forgetting (lambda = 0.85 over up to 50 databases), which beat the
    # paper's hard window of N_t = 7 on both trajectory sets (docs/results.md, "Beyond the paper").
    # The paper's variants: window_size 1 or 7 with forgetting_factor 1.0.
    window_size: 50             # N_t
    forgetting_factor: 0.85     # lambda^age weights older databases; 1 = hard window
    slope_eps: 0.001            # lower bound of the inverse-superposition partial sums
    ridge: 0.0                  # 0 = the paper's QP
    weight_change_penalty: 0.0  # soft limit on the weight change between solves; 0 = the paper
    min_excitation: 0.0         # skip databases spanning less than this share of the play range
    # Validation gate (docs/model.md, "The validation gate"): new weights take effect only if
    # their equation error on the gate_history newest databases is not worse than that of the
    # weights in effect by more than gate_margin. false = the paper's identification.
    validation_gate: true
    gate_margin: 0.1
    gate_history: 20
    eps_abs: 1.0e-10            # ProxQP absolute tolerance
    max_iter: 10000
    # The model structure (model.*) is in piezo_ros config/model.yaml, shared with the
    # compensator: give that file after this one.
