# Segmentation of one demonstration, in time order.

# stamp: time of the update; frame_id: empty.
std_msgs/Header header

ActionSegment[] segments
