# piezo_sim stage: simulated Cedrat XYZ200M. Every physical parameter of an axis can be set
# as <axis>.<name>; the defaults (piezo_hysteresis/stage.py) are documented in the README.
stage:
  ros__parameters:
    frame_id: stage
    axes: ["x", "y", "z"]
    seed: 0
    max_simulated_gap: 60000    # [samples] a longer command gap is simulated as one minute of held input
    x:
      sensor_noise_v: 0.0002    # [V] rms, 2 nm at 0.1 V/um
      amplifier_gain: 20.0
