# piezo_identifier identifier: recursive QP over the N_t newest databases (paper Eq. 9).
identifier:
  ros__parameters:
    axis: "x"          # quoted: YAML reads a bare y as a boolean
    sample_time: 0.001          # [s]
    frame_id: stage
    window_size: 7              # N_t; 1 = classic one-database identification
    slope_eps: 0.001            # lower bound of the inverse-superposition partial sums
    ridge: 0.0                  # 0 = the paper's QP
    eps_abs: 1.0e-10            # ProxQP absolute tolerance
    max_iter: 10000
    model:
      n_play: 11
      max_input: 3.0
      n_superposition: 11
      output_min: -3.3
      output_max: 3.3
      n_creep: 11
      n_eigenvalues: 6
