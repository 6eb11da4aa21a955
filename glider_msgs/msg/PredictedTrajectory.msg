# A glider's predicted trajectory over its horizon, computed at step k and shared with
# its neighbours (non-cooperative DMPC, Section 3.2: followers use the predictions of
# step k-1). Element j of each state array is the prediction for step k + j (j = 0 is
# the state the prediction started from, Np + 1 elements); element j of each input
# array is applied over [t_(k+j), t_(k+j+1)) (Np elements, held after the control
# horizon Nc). One array per field, not a sequence of sub-messages: rclpy converts a
# float64[] in one copy but a sub-message element by element, which made this message
# and the inboxes carrying it the controllers' largest cost over DDS (docs/ros.md).
# An optional array is empty when the controller does not predict that quantity (the
# ADRC predicts nothing but its course held; the DMPC shares its positions only).
# Frames and units: see GliderState.msg.

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint16 glider_id                     # the glider that predicted (1..N)
uint64 step_index                    # k: the step at which the prediction was made
uint64 incarnation                   # the predicting controller's incarnation
uint16 leader_id                     # the leader this glider follows at step k (0 = none known)
bool is_leader                       # true when the predicting glider is the formation leader
float64 dt_s                         # time between consecutive states (s, > 0)
float64[] x_m                        # predicted position east in the mission frame (m), Np + 1 elements
float64[] y_m                        # predicted position north in the mission frame (m), as many as x_m
float64[] heading_rad                # predicted heading through water, ENU yaw (rad, (-pi, pi]): empty or as many as x_m
float64[] speed_through_water_mps    # predicted horizontal speed through water (m/s): empty or as many as x_m
float64[] pitch_cmd_rad              # predicted pitch magnitude, as ControlCommand.pitch_cmd_rad (rad): empty or Np elements
float64[] buoyancy_cmd_ml            # predicted net buoyancy magnitude, as ControlCommand.buoyancy_cmd_ml (mL): empty or Np elements
