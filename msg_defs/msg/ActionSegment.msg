# One action segment of a demonstration, found by the Competitive Layer Model:
# the consecutive frames whose winning layer is `layer`.

# stamp: time of the update; frame_id: empty.
std_msgs/Header header

# Time of the first and of the last frame of the segment (inclusive).
builtin_interfaces/Time start
builtin_interfaces/Time end

# Frame indices of the first and of the last frame (inclusive, 0-based).
uint32 start_frame
uint32 end_frame

# Winning CLM layer (0-based) and the label learned for it (for example "empty",
# "object_1"); empty when the layer has no learned label.
uint32 layer
string label

# Mean activity of the winning layer over the segment, in [0, 1].
float64 confidence
