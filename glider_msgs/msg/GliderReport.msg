# A glider's report to the leader evaluator at step k: its own navigation fix and
# charge (what the evaluator may know of it), sent over the comms channel.
# Frames and units: see GliderState.msg.

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint16 glider_id                     # the reporting glider (1..N)
uint64 step_index                    # k: the step of the fix reported
uint64 incarnation                   # the reporting controller's incarnation

float64 x_m                          # own estimated position east in the mission frame (m)
float64 y_m                          # own estimated position north in the mission frame (m)
float64 battery_fraction             # own remaining battery charge (dimensionless, [0, 1])
bool entering_silent_zone            # the glider is in, or one step from, a silent zone (from its own fix and plan)
