# A constant-angular-velocity spiral of x and y (sensor volts of the bipolar stage).
#   ros2 run piezo_bringup run_loop --axes x,y --set spiral
/**/planner:
  ros__parameters:
    pattern: spiral
    scan_axes: ["x", "y"]
    scan_centre: [0.0, 0.0]
    scan_amplitude: [2.5, 2.5]
    revolutions_per_s: 20.0     # [Hz]
    spiral_period: 2.0          # [s] out and back in
    ramp_time: 0.5
