# The paper's set A for the unipolar stage (piezo_ros/config/unipolar.yaml): the same
# displacements, {-30, 0, 30} um about the range's centre, read by a sensor in um with an
# offset of 120 um. Floats, not integers (the parameter is a list of doubles).
/**/planner:
  ros__parameters:
    final_states: [90.0, 120.0, 150.0]
    start: 120.0
