# The paper's set B (Sec. 5.4): final states {-3, -1, 0, 1, 3} sensor volts; small and full ranges alternate.
/**/planner:
  ros__parameters:
    final_states: [-3.0, -1.0, 0.0, 1.0, 3.0]
