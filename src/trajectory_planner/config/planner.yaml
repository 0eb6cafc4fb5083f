# trajectory_planner planner: pick-and-place y_d in chunks (paper Sec. 5.2).
/**/planner:
  ros__parameters:
    axis: "x"          # quoted: YAML reads a bare y as a boolean
    sample_time: 0.001          # [s] 1 kHz as in the paper
    frame_id: stage
    move_time_min: 0.4          # [s] quintic move durations are drawn in [min, max]
    move_time_max: 1.2
    dwell_time_min: 0.3         # [s] stationary dwells
    dwell_time_max: 1.0
    order: random               # random (seeded) or cyclic
    seed: 0
    duration: 60.0              # [s] 0 = endless
    rate_factor: 1.0            # 1 = real time; > 1 faster for tests
    chunk_size: 10              # samples per message (docs/ros.md: chosen by measurement)
    max_lead: 4.0               # [s] at most this far ahead of the compensator's next command (0 = no bound)
    start_when: ["desired:1"]   # topic:n matched subscribers, or ready:NODE (the handshake), before sample 0
    start_delay: 0.0            # [s] further wait after start_when (not needed with the handshake)
    exit_when_done: true
    resume: true                # started mid-run (a restart): continue after the compensator's last command
    resume_timeout: 3.0         # [s] longest wait for the compensator's /diagnostics (where to resume)
    final_states: [-3.0, -1.0, 0.0, 1.0, 3.0]
    pattern: pick_and_place     # or raster, lissajous, spiral (scan_*.yaml), file (trajectory_file)
    y_limits: [-10.0, 10.0]     # [sensor V] the stage's output range: a trajectory outside is refused
    max_rate: 1333.0            # [sensor V/s] 1000 V/s slew x 4/3 V/V: a faster trajectory is refused
