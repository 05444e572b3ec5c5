# All pair states of one frame, published once per frame.

# stamp: time of the frame (see InteractionPhase.header); frame_id: empty.
std_msgs/Header header

# Index of the frame on the scene clock, counted from the first frame (0-based).
uint64 frame_index

# One entry per finger-object, object-object and hand-object pair.
InteractionPhase[] phases
