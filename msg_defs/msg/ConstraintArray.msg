# Current set of constraints (the assembly so far). Published latched
# (transient-local) whenever a constraint is established or its estimate changes.

# stamp: time of the update; frame_id: empty.
std_msgs/Header header

Constraint[] constraints

# Objects in the order of their first interaction with another object.
string[] assembly_order
