# Consecutive samples of one signal of one axis, starting at sample index first_sample_index.
# Every sample of a run has a unique index k (t = k * sample_time from the run start), so a
# receiver can account for every sample: chunks of one topic tile 0, 1, 2, ... without gaps.
#
# Topics and units: <axis>/desired  y_d(k) desired sensor output [V]
#                   <axis>/command  x(k)   amplifier input voltage [V]
#                   <axis>/measured y(k)   strain-gauge sensor output [V]

std_msgs/Header header           # stamp: wall time the chunk was produced; frame_id: stage frame
string axis                      # stage axis: "x", "y" or "z"
uint64 first_sample_index        # k of values[0]
float64 sample_time              # T_s [s]
float64[] values                 # samples k = first_sample_index ... first_sample_index + len - 1 [V]
bool final                       # true on the last chunk of a run (the planner is done)
float64[] preview                # desired only, optional: y_d of the samples after this chunk [V], for a
                                 # compensator that inverts dynamics with preview (empty elsewhere)
