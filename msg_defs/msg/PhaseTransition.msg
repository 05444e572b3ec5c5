# A phase of one pair starts or ends: the events a robot reacts to.
#
# Two speeds of truth. A provisional event comes from the online filter p(x_t | y_1..t) the
# moment it crosses the decision thresholds (no lag; it may be withdrawn by a later opposite
# provisional event). A confirmed event comes from the fixed-lag smoothed decision, the state
# that is recorded (interaction_phases / hand_phases), one smoothing lag later. Every confirmed
# event is preceded by a provisional one of the same pair and direction.

# stamp: when the event was detected (the time of the newest frame); frame_id: empty.
std_msgs/Header header

# Kind of pair (InteractionPhase.KIND_*).
uint8 KIND_FINGER_OBJECT=0
uint8 KIND_OBJECT_OBJECT=1
uint8 KIND_HAND_OBJECT=2
uint8 kind

# Body names as in the scene file (see InteractionPhase).
string a
string b

# true: the phase starts; false: it ends.
bool start

# false: provisional (online filter); true: confirmed (smoothed decision).
bool confirmed

# The frame time the transition is dated to. For object-object phases detected as a rigid
# attachment, a start is dated back to when the parts came to rest together.
builtin_interfaces/Time dated

# Detection latency: header.stamp - dated, seconds (scene clock).
float64 latency_s
