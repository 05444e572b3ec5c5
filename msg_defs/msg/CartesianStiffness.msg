# Cartesian stiffness setpoint for an impedance controller, from the variance
# criterion over aligned kinesthetic demonstrations: Kd = Kb * lambda_star.

# stamp: time the setpoint applies to; frame_id: the compliance frame in which
# the stiffness is expressed (the reference object's frame).
std_msgs/Header header

# Diagonal stiffness [x y z rx ry rz]: translation in N/m, rotation in Nm/rad,
# after clamping to the configured limits.
float64[6] stiffness

# Damping ratio (dimensionless, 1.0 = critically damped) the controller should
# derive its damping from.
float64 damping_ratio

# Name of the object whose frame the segment is referenced to.
string reference_object

# Variable of interest per axis [x y z rx ry rz]: which of position or force the
# demonstrations keep consistent along that axis.
uint8 MODE_POSITION=0
uint8 MODE_FORCE=1
uint8[6] axis_mode

# Index of the segment (between two segmentation points) this setpoint belongs to.
uint32 segment_index
