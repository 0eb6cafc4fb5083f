# The MPI model structure (paper Eq. 5, docs/model.md), one home for the compensator and the
# identifier: the weights carry their structure and the compensator refuses weights of
# another, so both nodes read this one file after their own:
#   ros2 run piezo_identifier identifier --ros-args \
#       --params-file $(ros2 pkg prefix piezo_identifier)/share/piezo_identifier/config/identifier.yaml \
#       --params-file $(ros2 pkg prefix piezo_ros)/share/piezo_ros/config/model.yaml
# (run_loop and the launch file do this). "/**": nodes that declare no model.* ignore it.
# The values are the defaults of piezo_hysteresis/runtime/parameters.py (MODEL), written out
# to be edited; a stage variant's file (config/unipolar.yaml beside it) comes after it.
# After, not before, the node's own file: rcl applies node sections in the order their keys first
# appear, and this "/**" before "/**/identifier" would put every later "/**" value under the
# node file's.
/**:
  ros__parameters:
    sample_time: 0.001          # [s] T_s: the creep eigenvalues a_j = 1/(10^(j-1) T_s) follow it
    model:
      n_play: 11                # play operators n+1, including r_H0 = 0
      input_min: -3.0           # [V] operating range of the drive: play thresholds
      input_max: 3.0            #     i/(n+1) * (input_max - input_min)/2 about its centre
      n_superposition: 11       # inverse-superposition operators 2l+1 (odd)
      output_min: -3.3          # [output_unit] output range the superposition thresholds cover
      output_max: 3.3
      output_unit: V
      offset: false             # identify an offset weight w_0 (the paper's model has none)
      n_creep: 11               # creep operators on the first n_creep play thresholds
      n_eigenvalues: 6
