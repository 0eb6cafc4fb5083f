# A raster scan of x (fast) and y (slow): triangle lines with smoothed turnarounds, y stepping
# one line pitch per turnaround. Sensor volts of the bipolar stage (+-3 V: the paper's range).
#   ros2 run piezo_bringup run_loop --axes x,y --set raster [--line-rate 50]
/**/planner:
  ros__parameters:
    pattern: raster
    scan_axes: ["x", "y"]
    scan_centre: [0.0, 0.0]
    scan_amplitude: [2.5, 2.5]
    line_rate: 10.0             # [Hz] lines per second
    lines: 16
    turnaround: 0.1             # fraction of a line
    slow_axis: step             # or ramp
    ramp_time: 0.5              # [s] from rest at the centre into the pattern
