# A glider's predicted trajectory over its horizon, computed at step k and shared with
# its neighbours (non-cooperative DMPC, Section 3.2: followers use the predictions of
# step k-1). states[j] is the prediction for step k + j (states[0] is the state the
# prediction started from); inputs[j] is applied over [t_(k+j), t_(k+j+1)).
# Frames and units: see GliderState.msg.

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint16 glider_id                     # the glider that predicted (1..N)
uint64 step_index                    # k: the step at which the prediction was made
uint64 incarnation                   # the predicting controller's incarnation
uint16 leader_id                     # the leader this glider follows at step k (0 = none known)
bool is_leader                       # true when the predicting glider is the formation leader
float64 dt_s                         # time between consecutive states (s, > 0)
TrajectoryState[] states             # Np + 1 predicted states, from step k to step k + Np
TrajectoryInput[] inputs             # Np predicted inputs (held constant after the control horizon Nc)
