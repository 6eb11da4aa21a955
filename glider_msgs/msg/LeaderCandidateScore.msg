# One row of a leader evaluation's score table (Section 4.3, Eqs. 44-47).

uint16 glider_id                     # the candidate (1..N)
float64 energy_fraction              # E_i: remaining energy state (dimensionless, [0, 1])
float64 distance_to_center_m         # ||p_i - p_center||: distance to the formation centre (m, >= 0)
float64 position_match               # P_match,i = exp(-d^2 / (2 sigma_p^2)) (dimensionless, [0, 1])
float64 comm_quality                 # C_comm,i from the link history: delivery ratio and recency (dimensionless, [0, 1])
float64 energy_normalized            # E_bar_i: energy indicator normalised over the candidates (dimensionless, [0, 1])
float64 position_normalized          # P_bar_match,i: position indicator normalised over the candidates (dimensionless, [0, 1])
float64 comm_normalized              # C_bar_comm,i: communication indicator normalised over the candidates (dimensionless, [0, 1])
float64 score                        # J_eval(i) = w1 E_bar + w2 P_bar + w3 C_bar (dimensionless; 0 when ineligible)
bool energy_eligible                 # E_i >= E_th (Eq. 44)
bool position_eligible               # P_match,i >= P_th (Eq. 44)
bool reachable                       # the evaluator heard from this glider recently enough to judge it
bool eligible                        # member of Omega_candidate: all of the above
