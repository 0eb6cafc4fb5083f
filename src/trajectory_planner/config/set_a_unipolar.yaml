# The paper's set A for the unipolar stage (piezo_ros/config/unipolar.yaml): the same
# displacements, {-30, 0, 30} um about the range's centre, read by a sensor in um with an
# offset of 120 um. Floats, not integers (the parameter is a list of doubles).
/**/planner:
  ros__parameters:
    final_states: [90.0, 120.0, 150.0]
    start: 120.0
    y_limits: [20.0, 220.0]     # [um] the sensor's range (120 um +- the 100 um half-stroke)
    max_rate: 23529.0           # [um/s] fastest |dy_d/dt|: 1000 V/s slew x 23.5 um/V
