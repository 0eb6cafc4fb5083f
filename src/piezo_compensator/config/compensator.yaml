# piezo_compensator compensator: x = Gamma^-1[y_d] (paper Eq. 6), databases of N_k samples.
/**/compensator:
  ros__parameters:
    axis: "x"          # quoted: YAML reads a bare y as a boolean
    frame_id: stage
    nominal_gain: 1.3333333333333333  # [V/V] before the first weights: 20 V sensor span / 15 V input span
    x_min: -7.5                 # [V] amplifier input range (x20 -> +-150 V)
    x_max: 7.5
    rest_input: 0.0             # [V] amplifier input before the first command (the model starts relaxed there)
    slew_rate: 1000.0           # [V/s] largest command rate (1 V per sample); assumption, set your amplifier's
    database_size: 1000         # N_k
    slope_eps: 0.001            # incoming weights must keep inverse-superposition slopes above this
    weights_delay: 100          # [samples] after the end of their database new weights take effect
    weights_wait: 0.0           # [s] hold the sample where weights are due until they arrive (0 = real time: never)
    measurement_timeout: 0.5    # [s] a longer sensor silence ends the database being filled
    history_samples: 65536      # commands kept for pairing with late measurements
    causality_tolerance: 0.5    # [s] a measurement stamped this much before our command for it is a predecessor's (restart);
                                #     desired chunks published this much before the node started are not commanded
    handover_file: ""           # restart handover record (memory-mapped, local disk or /dev/shm), e.g.
                                #     /dev/shm/piezo_compensator_x.handover; one per axis and run. Empty: none
    handover_max_age: 10.0      # [s] an older record is not resumed
    handover_wait: 3.0          # [s] first command after a restart waits this long for the stage's held_input report
    max_hold_simulated: 60000   # [samples] a gap in the commands is tracked as the amplifier holding, up to this
    # The model structure (model.*) is in piezo_ros config/model.yaml, shared with the
    # identifier: give that file after this one.
