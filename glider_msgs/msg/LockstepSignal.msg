# Lockstep of the distributed simulation: the simulator announces step k, the
# leader evaluator and the comms channel acknowledge that their part of step k is
# done (docs/mission.md, "Step semantics"; docs/ros.md).

uint8 SOURCE_SIMULATOR=0             # the simulator: step k begins (fixes and states of step k are out)
uint8 SOURCE_LEADER=1                # the leader evaluator: step k's evaluation is done
uint8 SOURCE_COMMS=2                 # the comms channel: step k's messages are all handled

std_msgs/Header header               # stamp: simulated time of step k; frame_id: mission frame name
uint64 step_index                    # k: the step this signal is about
uint8 source                         # one of SOURCE_*
uint64 incarnation                   # the sending node's incarnation; changes at every (re)start
int64 latest_evaluation_index        # SOURCE_LEADER: index of the newest announcement published (-1 none); else -1
