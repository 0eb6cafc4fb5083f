# 3-D pick-and-place (three axes at once): five final states in sensor volts, rows
#   home (0, 0, 0), (-3, -2, 1), (3, 1, -3), (-1, 3, 3), (1.5, -3, -1.5).
# One planner per axis takes its coordinate; with the same seed and distinct coordinates per
# axis they draw the same moves (piezo_hysteresis.runtime.trajectory.pick_and_place_3d), so the
# stage travels between these points. Every axis spans the paper's full range +-3 V.
/x/planner:
  ros__parameters:
    final_states: [0.0, -3.0, 3.0, -1.0, 1.5]
/y/planner:
  ros__parameters:
    final_states: [0.0, -2.0, 1.0, 3.0, -3.0]
/z/planner:
  ros__parameters:
    final_states: [0.0, 1.0, -3.0, 3.0, -1.5]
