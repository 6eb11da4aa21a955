# The command one glider's controller issues for step k, applied over [t_k, t_k+1).
#
# The horizontal-plane controllers of the paper act through pitch and buoyancy
# magnitudes; the plant's dive/climb cycle gives them their sign (nose down and
# negative buoyancy on a dive, the reverse on a climb). The heading autopilot holds
# heading_cmd_rad. Frames and units: see GliderState.msg.

uint8 MODE_DORMANT=0                 # control suspended: attitude and buoyancy held (silent zone)
uint8 MODE_ACTIVE=1                  # the controller's own law is in force
uint8 MODE_FALLBACK=2                # reachability lost: saturated heading-error pitch law of Section 4.1
uint8 MODE_TRANSITION=3              # sigmoid blend from the mode being left to the new one (Eq. 43)

uint8 CONTROLLER_ENHANCED_DMPC=0     # the paper's method
uint8 CONTROLLER_CONVENTIONAL_MPC=1  # baseline MPC
uint8 CONTROLLER_ADRC=2              # baseline active disturbance rejection control

uint8 SOLVER_NOT_RUN=0               # no optimisation this step (dormant, fallback, ADRC)
uint8 SOLVER_SOLVED=1                # solved to tolerance
uint8 SOLVER_SOLVED_INACCURATE=2     # solver stopped with a reduced-accuracy solution
uint8 SOLVER_MAX_ITERATIONS=3        # iteration limit reached; a fallback command was used
uint8 SOLVER_PRIMAL_INFEASIBLE=4     # constraints infeasible; a fallback command was used
uint8 SOLVER_DUAL_INFEASIBLE=5       # problem unbounded; a fallback command was used
uint8 SOLVER_NON_FINITE=6            # non-finite data or result; a fallback command was used
uint8 SOLVER_ERROR=7                 # any other solver failure; a fallback command was used

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint16 glider_id                     # the glider this command is for (1..N)
uint64 step_index                    # k: the step this command answers; the simulator rejects any other
uint64 incarnation                   # the sending controller's incarnation; changes at every (re)start

uint8 controller                     # one of CONTROLLER_*
uint8 mode                           # one of MODE_*
uint8 transition_from_mode           # with MODE_TRANSITION: the mode being left (MODE_*), else equal to mode
float64 transition_fraction          # sigma(tau) of Eq. (43): 0 = all old mode, 1 = all new mode (dimensionless, [0, 1])

float64 pitch_cmd_rad                # commanded pitch magnitude (rad, [0, 35 deg])
float64 buoyancy_cmd_ml              # commanded net buoyancy magnitude (mL, [0, 400])
float64 heading_cmd_rad              # course the heading autopilot holds, ENU yaw (rad, (-pi, pi])
float64 crab_angle_rad               # heading pre-compensation Delta psi_c included in heading_cmd_rad (rad)
bool reachable                       # false when |Vc sin(beta)| > |Vr|: the track cannot be held (Section 4.1)

float64 rui                          # Reconfiguration Urgency Index Psi (dimensionless, >= 0)
float64 weight_scale_eta             # adaptive weight scale eta(Psi) of Q_adj = eta Q0 (dimensionless, [1, 3])

geometry_msgs/Vector3 current_estimate_mps  # the controller's own current estimate: x east, y north, z up (m/s)

uint8 solver_status                  # one of SOLVER_*
uint32 solver_iterations             # iterations the solver used this step (0 when not run)
float64 solve_time_s                 # wall-clock time of the solve (s); diagnostic only, not reproducible
