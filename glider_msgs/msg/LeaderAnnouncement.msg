# The formation leader, with the whole score table of the evaluation that chose it,
# so that every choice can be explained afterwards. Published latched (transient local).

uint8 TRIGGER_INITIAL=0              # the mission's first assignment
uint8 TRIGGER_SILENT_ZONE_EXIT=1     # first communication after the silent zone
uint8 TRIGGER_PERIODIC=2             # periodic re-evaluation
uint8 TRIGGER_LEADER_LOST=3          # the current leader is down or unheard
uint8 TRIGGER_MANUAL=4               # requested by an operator

std_msgs/Header header               # stamp: simulated time of the evaluation; frame_id: mission frame name
uint64 step_index                    # the simulation step of the evaluation
uint64 evaluation_index              # counts evaluations from 0 over the mission
uint8 trigger                        # one of TRIGGER_*

uint16 leader_id                     # the leader from now on (1..N)
uint16 previous_leader_id            # the leader before this evaluation (0 = none)
bool switched                        # true when leader_id differs from previous_leader_id
bool no_eligible_candidate           # true when Omega_candidate was empty and the current leader was kept

builtin_interfaces/Time switch_start_time  # t0 of the authority switch, Eq. (48), simulated time
float64 authority_decay_rate_per_s   # k of Eq. (48): authority moves as exp(-k (t - t0)) (1/s, > 0)

float64 weight_energy                # w1 of Eq. (47) (dimensionless)
float64 weight_position              # w2 of Eq. (47) (dimensionless)
float64 weight_comm                  # w3 of Eq. (47) (dimensionless); w1 + w2 + w3 = 1
float64 energy_threshold             # E_th of Eq. (44) (dimensionless, [0, 1])
float64 position_match_threshold     # P_th of Eq. (44) (dimensionless, [0, 1])
float64 position_tolerance_m         # sigma_p of Eq. (45) (m, > 0)
geometry_msgs/Point formation_center # p_center used for the position match: x east, y north (m); z unused (0)

LeaderCandidateScore[] candidates    # one row per glider, eligible or not, in glider_id order
