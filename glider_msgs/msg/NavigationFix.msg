# The glider's own navigation solution at step k: what its controller may know of itself.
#
# Position comes from a GPS fix at the surface or from dead reckoning in between;
# heading from the compass, depth from the pressure sensor, attitude and buoyancy
# from the glider's own sensors. It is an estimate: its error is part of the
# simulation, and the true state is only in GliderState.
# Frames and units: see GliderState.msg.

uint8 SOURCE_GPS=0                   # position from a GPS fix at the surface
uint8 SOURCE_DEAD_RECKONING=1        # position propagated from the last fix with the speed through water
uint8 SOURCE_ACOUSTIC=2              # position from an acoustic positioning system

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint16 glider_id                     # 1..N; matches the namespace /glider_<glider_id>
uint64 step_index                    # k: the simulation step this fix belongs to

uint8 position_source                # one of SOURCE_*
float64 x_m                          # estimated position east in the mission frame (m)
float64 y_m                          # estimated position north in the mission frame (m)
float64 position_std_m               # 1-sigma horizontal position uncertainty (m, >= 0)
float64 time_since_gps_fix_s         # simulated time since the last GPS fix (s, >= 0)
float64 depth_m                      # measured depth, positive down (m)
float64 heading_rad                  # compass heading, ENU yaw (rad, (-pi, pi])
float64 speed_through_water_mps      # estimated horizontal speed through water (m/s, >= 0)
float64 pitch_rad                    # measured pitch, positive nose up (rad)
float64 net_buoyancy_ml              # buoyancy engine setting as the glider measures it, positive up (mL)

float64 energy_used_j                # energy drawn from the battery since mission start (J, >= 0)
float64 battery_fraction             # remaining battery charge (dimensionless, [0, 1])

bool in_silent_zone                  # true when the glider's mission plan puts it inside a silent zone
