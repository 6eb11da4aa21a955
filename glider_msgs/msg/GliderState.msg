# Ground-truth state of one glider at simulation step k, as integrated by the simulator.
#
# This is what really happened, published for analysis and recorded in the bag.
# Controllers must not subscribe to it: they see only NavigationFix (their own
# navigation solution) and what the comms channel delivers.
#
# Frames and conventions (the same in every glider_msgs type):
# - Mission frame: a local East-North-Up tangent plane fixed to the mission origin;
#   x_m east, y_m north, metres.
# - Depth: metres below the sea surface, positive down.
# - Heading and course: ENU yaw, radians, counter-clockwise from +x (east), wrapped
#   to (-pi, pi]; the model x' = v cos(psi), y' = v sin(psi) of the paper uses it.
# - Pitch: body pitch, radians, positive nose up (FLU body frame); negative on a dive.
# - Net buoyancy: millilitres of displaced-volume change relative to neutral;
#   positive makes the glider rise, negative makes it sink.
# - Time: header.stamp is the simulated time of step k (the simulator's /clock),
#   never wall time.

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint16 glider_id                     # 1..N; the glider's namespace is /glider_<glider_id>; 0 is never a glider
uint64 step_index                    # k: this state holds at t = t_start + k * dt

float64 x_m                          # position east in the mission frame (m)
float64 y_m                          # position north in the mission frame (m)
float64 depth_m                      # depth below the surface, positive down (m)
float64 heading_rad                  # heading of the velocity through water, ENU yaw (rad, (-pi, pi])
float64 course_over_ground_rad       # direction of the velocity over ground, ENU yaw (rad, (-pi, pi])
float64 speed_through_water_mps      # horizontal speed relative to the water (m/s, >= 0)
float64 speed_over_ground_mps        # horizontal speed relative to the sea floor (m/s, >= 0)
float64 vertical_speed_mps           # rate of change of depth, positive when descending (m/s)
float64 pitch_rad                    # body pitch, positive nose up (rad)
float64 net_buoyancy_ml              # net buoyancy after depth-dependent loss, positive up (mL)

float64 energy_used_j                # energy drawn from the battery since mission start (J, >= 0)
float64 battery_fraction             # remaining battery charge, 1 = full, 0 = empty (dimensionless, [0, 1])

bool in_silent_zone                  # true while the glider is inside a communication silent zone

geometry_msgs/Vector3 current_mps    # true ocean current at the glider: x east, y north, z up (m/s)
