# One database of N_k consecutive samples of drive voltage and measured output, collected
# by the compensator and turned into A_i, b_i, c_i by the identifier (paper Eq. 9).

std_msgs/Header header           # stamp: time of the last sample; frame_id: stage frame
string axis                      # stage axis: "x", "y" or "z"
uint32 database_index            # first_sample_index / N_k: databases start at multiples of N_k
uint64 first_sample_index        # sample index k of x[0] and y[0] in the run
float64 sample_time              # T_s [s]
string output_unit               # unit of y, e.g. "V" (sensor volts) or "m"
float64[] x                      # drive voltage at the amplifier input x(k) [V]
float64[] y                      # measured output y(k) [output_unit]
# Operator state before x[0], as the compensator tracked it from every command it sent
# (holds through missing samples included); empty if unknown. Lets the identifier start a
# database after a gap, or after its own restart, with the stage's hysteresis memory.
# Both are referred to the model's input centre x_c (operators on u = x - x_c; see Weights).
float64[] initial_play_state     # play outputs H_{r_Hi}[u](first_sample_index - 1), n+1 values [V]
float64[] initial_creep_state    # creep elements y_K(first_sample_index), row-major (n_K, m) [V]
