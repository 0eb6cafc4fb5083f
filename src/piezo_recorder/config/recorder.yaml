# piezo_recorder recorder: raw CDR -> rosbag2 (mcap) via rosbags.
/**/recorder:
  ros__parameters:
    output: ""                  # bag directory to create; required
    storage: mcap
    # stop_on_final: ["/x/measured", "/y/measured"]   # stop after the last sample of each axis (default: never)
    drain_time: 1.0             # [s]
    topics:
      - "x/desired:piezo_msgs/msg/SampleChunk"
      - "x/command:piezo_msgs/msg/SampleChunk"
      - "x/measured:piezo_msgs/msg/SampleChunk"
      - "x/database:piezo_msgs/msg/Database"
      - "x/weights:piezo_msgs/msg/Weights"
      - "/diagnostics:diagnostic_msgs/msg/DiagnosticArray"
