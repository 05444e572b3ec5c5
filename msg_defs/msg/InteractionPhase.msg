# Interaction state of one body pair (a, b) at one frame.
#
# A phase means the two bodies move as one rigid body because of contact. For
# finger-object pairs the state comes from the pair's linear-chain CRF (decided
# with hysteresis: on above the model's threshold, off below its release
# threshold); for object-object pairs from the CRF or, with the default model,
# from the rigid-attachment detector; for hand-object pairs it is the vote of the
# hand's fingers.

# stamp: time of the frame this state belongs to (scene clock, header stamps of
# the mocap poses or receive time, as the node is configured); frame_id: empty.
std_msgs/Header header

# Kind of pair.
uint8 KIND_FINGER_OBJECT=0
uint8 KIND_OBJECT_OBJECT=1
uint8 KIND_HAND_OBJECT=2
uint8 kind

# Body names as in the scene file. `a` is a finger, hand or object; `b` an object.
string a
string b

# true while the pair is in an interaction phase (decoded state x_t = 1).
bool active

# Filtered probability p(x_t = 1 | y_1..t) in [0, 1]; with fixed-lag smoothing
# it is p(x_{t-lag} = 1 | y_1..t) and header.stamp is the time of frame t-lag.
# For hand-object pairs: the mean of its fingers' probabilities (for display;
# the state is the vote).
float64 probability

# false when a sample of a or b was missing in this frame (features zeroed).
bool observed
