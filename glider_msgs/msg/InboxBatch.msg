# Everything the comms channel delivered to one glider from the messages of step k,
# in one message (possibly empty), so that the receiver knows when step k's
# deliveries are complete (lockstep). Drops are reported as CommsEvent, not here.

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint64 step_index                    # k: the step whose messages these are
uint16 destination_id                # the receiving glider (1..N)

PredictedTrajectory[] trajectories   # the other gliders' predictions of step k that reached this glider
LeaderAnnouncement[] announcements   # the newest leader announcement, when it reached this glider (0 or 1)
