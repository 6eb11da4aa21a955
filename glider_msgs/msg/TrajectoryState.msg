# One predicted state of the linear prediction model x = [x, y, psi, v] (Section 3.1),
# in absolute mission-frame values (the nominal point added back).
# Frames and units: see GliderState.msg.

float64 x_m                          # position east in the mission frame (m)
float64 y_m                          # position north in the mission frame (m)
float64 heading_rad                  # heading through water, ENU yaw (rad, (-pi, pi])
float64 speed_through_water_mps      # horizontal speed through water (m/s)
