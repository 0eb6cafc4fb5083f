# The paper's set B for the unipolar stage (piezo_ros/config/unipolar.yaml):
# {-30, -10, 0, 10, 30} um about the range's centre, sensor in um with a 120 um offset.
/**/planner:
  ros__parameters:
    final_states: [90.0, 110.0, 120.0, 130.0, 150.0]
    start: 120.0
    y_limits: [20.0, 220.0]     # [um] the sensor's range (120 um +- the 100 um half-stroke)
    max_rate: 23529.0           # [um/s] fastest |dy_d/dt|: 1000 V/s slew x 23.5 um/V
