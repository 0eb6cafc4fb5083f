# The simulated XYZ200M behind a unipolar amplifier (stage.py: unipolar()): amplifier input
# -1 ... 7.5 V (-20 ... 150 V at gain 20), sensor reading micrometres with an offset
# (120 um at the centre of the input range, 3.25 V). A parameter file for every node of the
# loop ("/**": each node takes the parameters it declares), given after the node's own YAML:
#   ros2 run piezo_bringup run_loop --stage unipolar ...     (does this for you)
#   ros2 run piezo_compensator compensator --ros-args \
#       --params-file $(ros2 pkg prefix piezo_compensator)/share/piezo_compensator/config/compensator.yaml \
#       --params-file $(ros2 pkg prefix piezo_ros)/share/piezo_ros/config/unipolar.yaml
# The trajectory sets for it are trajectory_planner's set_a_unipolar.yaml / set_b_unipolar.yaml.
#
# The numbers follow from the bipolar defaults by the change of amplifier: the same
# actuator, its voltages scaled by 4.25 / 7.5 (the half-spans) about 3.25 V, so the paper's
# +-3 V model range becomes 3.25 +- 1.7 V and +-3.3 V of sensor output (0.1 V/um) becomes
# 120 +- 33 um.
/**:
  ros__parameters:
    amplifier: unipolar         # stage: the axis defaults of stage.UNIPOLAR_AXES
    x_min: -1.0                 # compensator: amplifier input range [V]
    x_max: 7.5
    rest_input: 3.25            # [V] the amplifier holds the working point before the run (as the stage's
                                #     x.rest_input_v); set 0.0 for both to start from an amplifier at 0 V
    nominal_gain: 23.529411765  # [um/V] before the first weights: 200 um stroke over 8.5 V
    model:
      input_min: 1.55           # [V] 3.25 - 1.7
      input_max: 4.95
      output_min: 87.0          # [um] 120 - 33
      output_max: 153.0
      output_unit: um
      offset: true              # the sensor offset is not known to the model
