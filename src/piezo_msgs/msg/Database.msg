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
