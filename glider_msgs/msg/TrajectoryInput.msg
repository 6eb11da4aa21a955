# One predicted input u = [theta, dB] of the prediction model (Section 3.1), absolute values.

float64 pitch_cmd_rad                # pitch magnitude (rad, [0, 35 deg])
float64 buoyancy_cmd_ml              # net buoyancy magnitude (mL, [0, 400])
