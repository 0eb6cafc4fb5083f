# A Lissajous scan of x and y (sensor volts of the bipolar stage).
#   ros2 run piezo_bringup run_loop --axes x,y --set lissajous
/**/planner:
  ros__parameters:
    pattern: lissajous
    scan_axes: ["x", "y"]
    scan_centre: [0.0, 0.0]
    scan_amplitude: [2.5, 2.5]
    frequencies: [10.0, 11.0]   # [Hz]
    phases: [0.0, 1.5707963267948966]   # [rad]
    ramp_time: 0.5
