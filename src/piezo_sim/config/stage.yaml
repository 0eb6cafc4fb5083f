# piezo_sim stage: simulated Cedrat XYZ200M. The physical parameters of each axis default to
# piezo_hysteresis/sim/stage.py (documented in docs/stage.md) for the chosen amplifier; any of them
# can be set as <axis>.<name>, e.g.
#     x:
#       sensor_noise: 0.0002    # [output unit] rms (bipolar: sensor volts, 2 nm at 0.1 V/um)
#       delay_s: 0.001          # an optional effect (0 = off)
/**/stage:
  ros__parameters:
    frame_id: stage
    axes: ["x", "y", "z"]
    amplifier: bipolar          # bipolar (+-7.5 V, sensor V about 0) or unipolar (-1 ... 7.5 V, sensor um)
    seed: 0
    max_hold_simulated: 60000   # [samples] a longer command gap is simulated as one minute of held input
    stale_tolerance: 0.5        # [s] commands stamped this long before the node started are replayed history: not simulated
