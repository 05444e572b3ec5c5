# A geometric constraint between two objects: the average relative transform of
# `child` in `parent`'s frame over their interaction phase(s).

# stamp: time the estimate was last updated; frame_id: the parent body's name.
std_msgs/Header header

# Body names as in the scene file.
string parent
string child

# Pose of the child in the parent's frame: translation in metres (child origin
# expressed in the parent frame), rotation as a unit quaternion (x, y, z, w).
geometry_msgs/Transform transform

# Spread of the samples around the mean: RMS translation deviation in metres and
# RMS rotation angle in radians.
float64 translation_spread
float64 rotation_spread

# Number of frames averaged into the estimate.
uint32 sample_count

# Time of the first frame of the interaction phase that created the constraint.
builtin_interfaces/Time time_established

# Position of this constraint in the assembly sequence (0 = first), ordered by
# time_established.
uint32 assembly_index
