# Weights of a modified Prandtl-Ishlinskii model identified from a window of databases,
# with the model structure they belong to, so that a receiver can check that they fit
# its operators before swapping them in (paper Eq. 5, 6 and 8, in the identified form with
# the drive and output referred to the centres of their ranges: docs/model.md).
#
# Units: x is the amplifier input voltage [V]; y is the displacement sensor output in the
# unit of `output_unit` (the simulated XYZ200M strain gauge reports volts).

uint8 STATUS_SOLVED = 0          # QP solved to tolerance; weights valid
uint8 STATUS_MAX_ITER = 1        # iteration limit reached; weights not valid
uint8 STATUS_INFEASIBLE = 2      # primal or dual infeasible; weights not valid
uint8 STATUS_REJECTED = 3        # data or solution rejected before or after the solve
uint8 STATUS_ERROR = 4           # solver raised; weights not valid
uint8 STATUS_SKIPPED = 5         # database not used (too little excitation); no solve
uint8 STATUS_GATED = 6           # solved, but held back by the validation gate: the weights below are the
                                 # candidate, for inspection; the weights in effect stay

std_msgs/Header header           # stamp: time the solve finished; frame_id: stage frame
string axis                      # stage axis: "x", "y" or "z"
uint32 database_index            # index of the newest database in the window (0 = first)
uint32 window_size               # number of databases N_t summed in this solve (Eq. 9)
string output_unit               # unit of y and of superposition_thresholds, e.g. "V" or "m"
float64 sample_time              # T_s [s]

# Model structure. The play and creep operators act on u = x - x_c and the inverse
# superposition on v = y - y_c, x_c and y_c the midpoints of the operating range
# (0 for the paper's symmetric case): S'[v] = H[u] + K[u] + w_0.
float64 input_min                    # operating range of the drive x: x_c = (input_min + input_max) / 2 [V]
float64 input_max                    # [V]
float64 output_min                   # range of y the superposition covers: y_c = (output_min + output_max) / 2 [output_unit]
float64 output_max                   # [output_unit]
bool has_offset                      # whether the model has the offset weight w_0 (offset_weight)
float64[] play_thresholds            # r_H on u, n+1 values, r_H0 = 0, increasing [V]
float64[] superposition_thresholds   # r'_S on v, 2l+1 values ascending, centre 0 [output_unit]
float64[] creep_thresholds           # r_K on u, increasing, >= 0 [V]
float64[] creep_eigenvalues          # a_K, m values, decreasing, > 0 [1/s]

# Weights (dimensionless where y and x share a unit; otherwise [V/output_unit] for w'_S)
float64[] play_weights               # w_H, n+1 values, w_H0 = 1 [1]
float64[] superposition_weights      # w'_S of the inverse superposition, 2l+1 values [V/output_unit]
float64[] creep_weights              # w_K, one per creep threshold [1]
float64 offset_weight                # w_0, 0 when has_offset is false [V]

# Solver report
uint8 status                     # one of STATUS_*
string status_message            # human-readable reason, empty when solved
float64 cost                     # QP objective 1/2 w'Aw + b'w + c/2 per sample [V^2]
float64 solve_time               # wall time of the QP solve and its polish [s]
bool polished                    # the solution is the exact minimiser on its active set (bit-reproducible)
uint32 active_constraints        # Kuhnen constraints active at the solution
# What the window's data determine (why a weight set may be weak)
uint32 window_rank               # numerical rank of the window's A, out of the number of weights
float64 window_condition         # largest over smallest eigenvalue of A; inf when singular [1]
float64 excited_input_min        # drive range over the window's databases [V]
float64 excited_input_max        # [V]
# Validation gate (identifier option validation_gate)
string gate                      # off | first | accepted | rejected
float64 gate_candidate_cost      # mean squared equation error of these weights on the newest databases [V^2]
float64 gate_in_effect_cost      # the same for the weights in effect [V^2]
uint32 gate_databases            # how many databases the gate validated on
