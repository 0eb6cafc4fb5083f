# The paper's set A (Sec. 5.3): final states {-3, 0, 3} sensor volts.
/**/planner:
  ros__parameters:
    final_states: [-3.0, 0.0, 3.0]
