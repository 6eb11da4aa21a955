# What the comms channel delivered to the leader evaluator from the messages of
# step k, and the fate of step k's trajectory exchange (for the communication
# quality indicator), in one message per step (lockstep).

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint64 step_index                    # k: the step whose messages these are
uint16 glider_count                  # N: the link matrices below are N x N, row-major [sender, receiver]

GliderReport[] reports               # the reports of step k that reached the evaluator
bool[] trajectory_attempted          # N*N: a prediction was offered from sender to receiver at step k (diagonal false)
bool[] trajectory_delivered          # N*N: it was delivered (a subset of trajectory_attempted)

# DDS keeps a latched topic's last message only while its writer lives: a restarted
# evaluator learns from the next field which leader the fleet follows and which
# evaluation index to continue after (docs/ros.md, "Dead nodes, restarts").
LeaderAnnouncement[] relayed_announcements  # the newest announcement the channel holds (relayed to the gliders at step k): 0 or 1
