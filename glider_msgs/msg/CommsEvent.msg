# The fate of one inter-glider message on the simulated comms channel. Every message
# the channel drops yields one event: a drop is never silence. (The comms channel node
# publishes drops only; what it delivered is in the InboxBatch / EvaluatorInbox
# messages. The in-process engine's run record keeps an event for every message.)

uint8 REASON_DELIVERED=0             # delivered to the destination
uint8 REASON_SILENT_ZONE=1           # dropped: sender or receiver inside a silent zone
uint8 REASON_RANGE=2                 # dropped: sender and receiver farther apart than the link range
uint8 REASON_RANDOM_LOSS=3           # dropped: random loss drawn from the scenario's seeded generator
uint8 REASON_NODE_DOWN=4             # dropped: the destination (or source) node is not alive, or missed the step's deadline

std_msgs/Header header               # stamp: simulated time at which the channel handled the message
uint64 step_index                    # the simulation step during which the message was handled
uint16 source_id                     # sending glider (1..N); 0 for the leader-election node
uint16 destination_id                # receiving glider (1..N)
string topic                         # the topic the message was sent on, e.g. /glider_2/predicted_trajectory
uint64 message_step_index            # the step_index carried by the message itself
bool delivered                       # true when delivered; then reason is REASON_DELIVERED
uint8 reason                         # one of REASON_*
float64 distance_m                   # horizontal distance between source and destination at handling time (m, >= 0)
